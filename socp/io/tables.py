"""A table of result rows in memory: a pandas DataFrame when pandas is installed, else the
list of dicts; and back. The sweep returns one (``apps/sweep``), the figures read one."""

from __future__ import annotations


def as_table(rows: list[dict], columns: list[str], frame: bool | None = None):
    """A pandas DataFrame when pandas is installed (or ``frame=True``), else the list of dicts."""
    if frame is False:
        return rows
    try:
        import pandas as pd
    except ImportError:
        if frame:
            raise
        return rows
    df = pd.DataFrame([{c: r.get(c) for c in columns} for r in rows], columns=columns)
    dtypes = {"iterations": "Int64", "reused": "boolean", "converged": "boolean", "verified": "boolean"}
    return df.astype({c: t for c, t in dtypes.items() if c in df.columns})


def as_records(table) -> list[dict]:
    """The inverse of :func:`as_table`: a list of dicts, missing values as None."""
    if hasattr(table, "to_dict"):
        return [{k: (None if _isnan(v) else v) for k, v in r.items()} for r in table.to_dict("records")]
    return list(table)


def _isnan(v) -> bool:
    try:
        return v is None or v != v
    except Exception:  # noqa: BLE001 - e.g. pandas.NA
        return True


__all__ = ["as_records", "as_table"]
