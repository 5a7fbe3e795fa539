"""``results.parquet``: the sweep's table as Parquet, when pyarrow is installed.

Every way of handing Python values to pyarrow (``pa.array``, ``Table.from_pylist``, NumPy
arrays included) first asks whether they are pandas objects, and that question imports
pandas (about 0.3 s of CPU in a process that otherwise never needs it). So the columns are
built from their Arrow buffers (validity bitmap, values, string offsets), with the types
``Table.from_pylist`` infers: null for a column of None, bool, int64, double (ints and
floats mixed), string. Any other column goes through ``pa.array`` (pandas, if installed,
is then imported as before).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _kind(values: list) -> str | None:
    """The Arrow type ``from_pylist`` infers for ``values`` when it is one built here."""
    present = [v for v in values if v is not None]
    if not present:
        return "null"
    if all(isinstance(v, bool) for v in present):
        return "bool"
    if all(isinstance(v, str) for v in present):
        return "string"
    if all(isinstance(v, float) or (isinstance(v, int) and not isinstance(v, bool) and -2**63 <= v < 2**63)
           for v in present):
        return "int64" if all(isinstance(v, int) for v in present) else "double"
    return None  # e.g. an int beyond int64: pa.array's own answer (an error, as from_pylist's)


def _bits(flags: np.ndarray):
    import pyarrow as pa

    return pa.py_buffer(np.packbits(flags, bitorder="little"))


def _column(values: list):
    """``values`` as a pyarrow Array, the type ``Table.from_pylist`` would give it."""
    import pyarrow as pa

    kind, n = _kind(values), len(values)
    if kind is None:
        return pa.array(values)
    if kind == "null":
        return pa.nulls(n)
    valid = np.array([v is not None for v in values], dtype=bool)
    nulls = int(n - valid.sum())
    validity = _bits(valid) if nulls else None
    if kind == "string":
        data = [v.encode() if v is not None else b"" for v in values]
        offsets = np.zeros(n + 1, dtype=np.int32)
        offsets[1:] = np.cumsum([len(b) for b in data])
        return pa.Array.from_buffers(pa.string(), n, [validity, pa.py_buffer(offsets), pa.py_buffer(b"".join(data))],
                                     null_count=nulls)
    dtype, arrow = {"bool": (bool, pa.bool_()), "int64": (np.int64, pa.int64()), "double": (np.float64, pa.float64())}[kind]
    raw = np.array([v if v is not None else 0 for v in values], dtype=dtype)
    data = _bits(raw) if kind == "bool" else pa.py_buffer(raw)
    return pa.Array.from_buffers(arrow, n, [validity, data], null_count=nulls)


def write_parquet(rows: list[dict], columns: list[str], path: Path) -> bool:
    """Write the table as Parquet (atomically) when pyarrow is installed; False otherwise."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    from ...io.atomic import open_atomic

    table = pa.Table.from_arrays([_column([r.get(c) for r in rows]) for c in columns], names=list(columns))
    with open_atomic(path, "wb") as f:
        pq.write_table(table, f)
    return True


__all__ = ["write_parquet"]
