"""Files and figures: every write is atomic; drawing a figure leaves the user's matplotlib
backend alone and never imports pyplot."""

import os
import subprocess
import sys

import pytest
from conftest import DATA

from socp.io import atomic


class Boom(RuntimeError):
    pass


def test_failed_write_keeps_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "summary.json"
    target.write_text("old\n")
    with pytest.raises(Boom):
        with atomic.open_atomic(target, "w") as f:
            f.write("new, but only half of it")
            raise Boom("disk full")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_failed_figure_keeps_the_old_file(tmp_path):
    class BrokenFigure:
        def savefig(self, f, **kwargs):
            f.write(b"\x89PNG half")
            raise Boom("renderer failed")

    target = tmp_path / "profile.png"
    target.write_bytes(b"old")
    with pytest.raises(Boom):
        atomic.save_figure(BrokenFigure(), target)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["profile.png"]


def test_written_file_has_the_usual_permissions(tmp_path):
    atomic.write_text(tmp_path / "sub" / "a.csv", "x\n")  # the folder is made too
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "sub" / "a.csv").stat().st_mode & 0o777 == 0o666 & ~umask


_PLOT_EVERY_FIGURE = """
import sys
import matplotlib
{select}
import numpy as np
from pathlib import Path
from socp.model import cycle_from_arrays, load_route
from socp.apps.solve import solve
from socp.apps.filtering import filter_cycles
from socp.io.outputs import write_filter_outputs, write_outputs
from socp.io.plots import plot_sweep

out = Path(sys.argv[1])
written = write_outputs(solve(load_route(sys.argv[2]), ds=20.0), out / "run")
v = np.concatenate([np.zeros(3), np.linspace(0, 30, 11), np.full(20, 30.0), np.linspace(30, 0, 11), np.zeros(3)])
fr = filter_cycles([cycle_from_arrays(np.arange(v.size), v, name="hill")], ds=10.0)
written += write_filter_outputs(fr, out / "filter")
rows = [{{"route": "r", "a": a, "b": b, "status": "optimal" if a + b < 5 else "infeasible",
         "fuel_l_per_100km": float(a + b) if a + b < 5 else None}} for a in (1, 2, 3) for b in (1, 2)]
written += plot_sweep(rows, ["a", "b"], out / "sweep")
assert {{p.name for p in written if p.suffix == ".png"}} == {{"profile.png", "filter.png", "fuel.png", "fuel_heatmap.png"}}
assert all(p.read_bytes()[:8] == b"\\x89PNG\\r\\n\\x1a\\n" for p in written if p.suffix == ".png")
print("BACKEND", matplotlib.rcParams._get_backend_or_none())
print("PYPLOT", "matplotlib.pyplot" in sys.modules)
"""


@pytest.mark.parametrize("select, backend", [('matplotlib.use("svg")', "svg"), ("", "None")])
def test_figures_leave_the_backend_alone(tmp_path, select, backend):
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    code = _PLOT_EVERY_FIGURE.format(select=select)
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path), str(DATA / "short_line.toml")], cwd=tmp_path,
                         env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert f"BACKEND {backend}" in out.stdout  # "None": still to be chosen by the user's first pyplot call
    assert "PYPLOT False" in out.stdout
