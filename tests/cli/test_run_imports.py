"""``socp run`` imports what it runs and nothing else (issue 28, item 4): no pandas, pyarrow,
Dask or tqdm (a bar only on a terminal); matplotlib not at all with ``--no-plot`` (with a figure,
in this process or in a figure process of its own where a core is free: ``io/figure_process.py``)."""

import subprocess
import sys

import pytest
from conftest import DATA

NEVER = ("pandas", "pyarrow", "dask", "distributed", "tqdm")
FIGURE = ("matplotlib", "PIL")


def _imported(stderr: str) -> set[str]:
    return {line.split("|")[-1].strip().split(".")[0] for line in stderr.splitlines() if line.startswith("import time:")}


@pytest.mark.parametrize("plot", [True, False], ids=["figure", "no-plot"])
def test_run_imports_only_what_it_uses(tmp_path, plot):
    args = ["-X", "importtime", "-m", "socp", "run", DATA / "short_line.toml", "--ds", "20", "--out", tmp_path / "o",
            "--quiet"] + ([] if plot else ["--no-plot"])
    r = subprocess.run([sys.executable, *map(str, args)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    got = _imported(r.stderr)
    assert "socp" in got and "numba" in got  # the listing is the process's own
    assert not got & set(NEVER), sorted(got & set(NEVER))
    assert (tmp_path / "o" / "profile.png").exists() == plot
    if not plot:
        assert not got & set(FIGURE), sorted(got & set(FIGURE))
