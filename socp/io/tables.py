"""A table of result rows in memory, the same whatever is installed: a list of row dicts that
knows its columns (``SweepTable``), a pandas DataFrame on request; and back to records. The
sweep returns one (``apps/sweep``), the figures read one."""

from __future__ import annotations


class SweepTable(list):
    """What :func:`socp.sweep` returns, whatever is installed: a list of rows (dicts, one per
    case, in the sweep's order) that knows its ``columns``; ``to_frame()`` makes a pandas
    DataFrame of it (pandas needed then)."""

    def __init__(self, rows, columns: list[str]):
        super().__init__(rows)
        self.columns = list(columns)

    def to_frame(self):
        import pandas as pd

        df = pd.DataFrame([{c: r.get(c) for c in self.columns} for r in self], columns=self.columns)
        dtypes = {"iterations": "Int64", "reused": "boolean", "converged": "boolean", "verified": "boolean"}
        return df.astype({c: t for c, t in dtypes.items() if c in df.columns})


def as_table(rows: list[dict], columns: list[str], frame: bool | None = None):
    """A :class:`SweepTable`; with ``frame=True`` a pandas DataFrame."""
    table = SweepTable(rows, columns)
    if not frame:
        return table
    try:
        return table.to_frame()
    except ImportError as exc:
        from ..errors import SocpError

        raise SocpError("sweep(frame=True) needs pandas: pip install \".[tables]\" (or pip install pandas)") from exc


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


__all__ = ["SweepTable", "as_records", "as_table"]
