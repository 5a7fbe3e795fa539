"""results.parquet is built from Arrow buffers (``sweep/parquet.py``), not through
``Table.from_pylist``, so that writing it does not import pandas: the same types and values
as ``from_pylist`` gives, and no pandas in the process that writes it."""

import math
import subprocess
import sys

import pytest

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

from socp.apps.sweep.parquet import write_parquet  # noqa: E402

ROWS = [  # the kinds of a sweep's columns: text, floats with gaps and NaN, ints, flags, a column of gaps
    {"case_id": "0af3", "route": "lines/é.toml", "mass_kg": 14000, "egu_power_max_kw": 180.0, "fuel_mj": 82.70164,
     "iterations": 5, "verified": True, "error": None, "min_charger_kw": None, "cpu_time_s": float("nan")},
    {"case_id": "17", "route": "", "mass_kg": 15500.5, "egu_power_max_kw": 60.0, "fuel_mj": None,
     "iterations": None, "verified": False, "error": "ScheduleError: interval 1", "min_charger_kw": None,
     "cpu_time_s": 0.25},
    {"case_id": "ff", "route": "braunschweig", "mass_kg": 16000, "egu_power_max_kw": 2**40, "fuel_mj": -1e-300,
     "iterations": 2**40, "verified": None, "error": "", "min_charger_kw": None, "cpu_time_s": None},
]
COLUMNS = list(ROWS[0]) + ["absent"]  # a column no row has: null, as from_pylist makes it


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


@pytest.mark.parametrize("rows", [ROWS, ROWS[:1], []])
def test_parquet_has_from_pylists_types_and_values(tmp_path, rows):
    path = tmp_path / "results.parquet"
    assert write_parquet(rows, COLUMNS, path)
    got = pq.read_table(path)
    want = pa.Table.from_pylist([{c: r.get(c) for c in COLUMNS} for r in rows], schema=None) if rows else None
    if want is None:
        assert got.num_rows == 0 and got.column_names == COLUMNS
        return
    assert got.schema == want.schema, (got.schema, want.schema)
    for c in COLUMNS:
        g, w = got.column(c).to_pylist(), want.column(c).to_pylist()
        assert len(g) == len(w) and all(_same(x, y) for x, y in zip(g, w)), (c, g, w)


def test_writing_it_imports_no_pandas(tmp_path):
    code = ("import sys\nfrom socp.apps.sweep.parquet import write_parquet\n"
            f"assert write_parquet({ROWS!r}, {COLUMNS!r}, {str(tmp_path / 'r.parquet')!r})\n"
            "print('pandas' in sys.modules)\n").replace("nan", "float('nan')")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
    assert pq.read_table(tmp_path / "r.parquet").num_rows == len(ROWS)
