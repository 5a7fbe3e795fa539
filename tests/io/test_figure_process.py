"""The sizing figure drawn in a process of its own (``socp.io.figure_process``): the same
PNG as drawn here, and drawn here when that process cannot do it."""

import json

import numpy as np
import pytest
from figure_checks import size_result
from test_figures import RECORD

from socp.io import figure_process
from socp.io.figure_process import FigureProcess
from socp.io.size_plots import draw_size_cost, figure_data

HISTORY = [{"sizes": {"battery_scale": 1.0, "generator_scale": 1.0}, "feasible": True, "total": 27.24},
           {"sizes": {"battery_scale": 0.5, "generator_scale": 0.6}, "feasible": False, "total": None}]


def _pixels(path):
    from matplotlib.image import imread

    return imread(str(path))


def _data():
    """A figure's data as a sizing's result gives it, through JSON (as the process reads it)."""
    result = size_result({**RECORD, "profiles": {}})
    data = figure_data(result)
    data["history"] = HISTORY
    return json.loads(json.dumps(data))


def test_the_figure_process_writes_the_png_drawn_here(tmp_path):
    data = _data()
    with FigureProcess() as figures:
        assert figures.proc is not None and figures.proc.poll() is None  # started, waiting for the data
        figures.draw("size_cost", data, tmp_path / "there.png")
        written = figures.wait()
        assert figures.proc is None and figures.drawn_there == 1  # ended, having drawn it
    assert written == tmp_path / "there.png"
    from socp.io.atomic import save_figure

    save_figure(draw_size_cost(data), tmp_path / "here.png")
    there, here = _pixels(tmp_path / "there.png"), _pixels(tmp_path / "here.png")
    assert there.shape == here.shape and np.array_equal(there, here)
    # what it shows: the infeasible size on its axis, the evaluated cost, the optimum
    assert there.shape[0] > 300 and there.std() > 0.01


def test_a_figure_the_process_cannot_draw_is_drawn_here_with_its_error(tmp_path):
    with FigureProcess() as figures:
        figures.draw("no such figure", _data(), tmp_path / "x.png")
        with pytest.raises(KeyError, match="no such figure"):
            figures.wait()  # the process answered nothing: drawn here, which raises
    assert not (tmp_path / "x.png").exists()


def test_no_process_draws_here(tmp_path, monkeypatch):
    def refuse(*args, **kwargs):
        raise OSError("no processes here")

    monkeypatch.setattr(figure_process.subprocess, "Popen", refuse)
    figures = FigureProcess()
    assert figures.proc is None
    figures.draw("size_cost", _data(), tmp_path / "here.png")
    assert figures.wait().stat().st_size > 10_000


def test_a_command_that_ends_without_a_figure_ends_the_process_at_once():
    import time

    figures = FigureProcess()
    proc = figures.proc
    start = time.perf_counter()
    figures.close()
    assert proc.returncode is not None and time.perf_counter() - start < 0.5  # not its imports waited for


def test_a_runs_figures_drawn_there_are_those_drawn_here(tmp_path, short_route):
    """``socp run``'s figures in the figure process: the run's Result crosses pickled (its
    reference driven on a thread beside the solve taken first), the PNGs are the pixels
    drawn here, in the order handed over."""
    import socp
    from socp.io.plots import plot_result

    result = socp.solve(short_route, ds=10.0, summary_ahead=True)
    assert result._reference_ahead is not None and result._reference is None
    with FigureProcess(kinds=("result", "signals")) as figures:
        figures.draw("result", result, tmp_path / "one.png")
        figures.draw("result", result, tmp_path / "two.png")
        assert figures.wait() == tmp_path / "two.png" and figures.proc is None
        assert figures.drawn_there == 2  # not drawn here after a failure there
    assert result._reference is not None  # driven here before the result crossed
    plot_result(result, tmp_path / "here.png")
    here = _pixels(tmp_path / "here.png")
    for name in ("one.png", "two.png"):
        there = _pixels(tmp_path / name)
        assert there.shape == here.shape and np.array_equal(there, here)


def test_data_that_cannot_cross_is_drawn_here(tmp_path, short_route):
    import socp

    result = socp.solve(short_route, ds=10.0)
    result.notes.append(lambda: None)  # a lambda does not pickle
    with FigureProcess(kinds=("result",)) as figures:
        figures.draw("result", result, tmp_path / "here.png")
        assert figures.proc is None  # given up at once
        figures.wait()
    assert (tmp_path / "here.png").stat().st_size > 10_000


def test_socp_run_draws_its_figure_in_the_figure_process(tmp_path, monkeypatch):
    """The CLI hands profile.png over where two cores are there, and the file is written."""
    from socp.cli import main
    from socp.io import figure_process as fp

    kinds = []
    real = fp.FigureProcess.__init__

    def spy(self, spawn=True, kinds_=("size_cost",), **kw):
        kinds.append(kw.get("kinds", kinds_))
        real(self, spawn, **kw)

    monkeypatch.setattr(fp.FigureProcess, "__init__", spy)
    monkeypatch.setattr(fp, "a_core_is_free", lambda: True)
    route = tmp_path / "line.toml"
    from conftest import DATA

    route.write_text((DATA / "short_line.toml").read_text())
    assert main(["run", str(route), "--quiet", "--out", str(tmp_path / "out")]) == 0
    assert kinds == [("result", "signals")]
    assert (tmp_path / "out" / "profile.png").stat().st_size > 10_000


def test_a_busy_machine_draws_socp_runs_figure_in_socp_itself(tmp_path, monkeypatch):
    from socp.cli import main
    from socp.io import figure_process as fp

    def refuse(*args, **kwargs):
        raise AssertionError("no figure process where no core is free")

    monkeypatch.setattr(fp.FigureProcess, "__init__", refuse)
    monkeypatch.setattr(fp.os, "getloadavg", lambda: (64.0, 64.0, 64.0))
    assert not fp.a_core_is_free()
    from conftest import DATA

    assert main(["run", str(DATA / "short_line.toml"), "--quiet", "--out", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "profile.png").stat().st_size > 10_000
