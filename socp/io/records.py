"""A results table (a pandas DataFrame, or already a list of dicts) as plain records."""

from __future__ import annotations


def as_records(table) -> list[dict]:
    """A list of dicts, missing values as None (the inverse of ``apps.sweep.store.as_table``)."""
    if hasattr(table, "to_dict"):
        return [{k: (None if _isnan(v) else v) for k, v in r.items()} for r in table.to_dict("records")]
    return list(table)


def _isnan(v) -> bool:
    try:
        return v is None or v != v
    except Exception:  # noqa: BLE001 - e.g. pandas.NA
        return True
