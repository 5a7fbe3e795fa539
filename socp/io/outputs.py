"""The files ``socp run`` and ``socp filter`` write into their output folder, each atomically.

An output folder holds the files of one run only: before writing into a folder that holds
an earlier run (its summary.json is socp's), the files of this list that the run does not
write (that run's figures, say) are removed. Nothing else in the folder is touched; a
folder that holds another command's outputs (a sweep's, a sizing's) is refused before any
solving (:func:`socp.io.out_dir.check_out_dir`, whose table names each command's files).
"""

from __future__ import annotations

import dataclasses
import functools
import json
from pathlib import Path

import numpy as np

from ..core.chargers import charging_table
from ..core.result import Result, time_cycle
from ..model import InputError
from .atomic import write_text
from .fastsim import fastsim2_cycle_csv, fastsim_cycle_csv
from .file_names import FASTSIM2_FILE, FASTSIM_FILE, RUN_FILES, SWEEP_FILES
from .plots import plot_filter, plot_result, plot_signals
from .report import csv_text, summary_json

CYCLE_FORMATS = ("socp", "fastsim")


def write_outputs(result: Result, out_dir: Path, plot: bool = True, summary: dict | None = None,
                  cycle: tuple[np.ndarray, np.ndarray] | None = None, removed: list | None = None,
                  cycle_format: str = "socp", figure_process=None) -> list[Path]:
    """Profile CSV, 1 Hz cycle CSV, summary JSON (and figure); returns the paths written.
    ``removed`` (a list) receives the earlier run's files taken out of the folder;
    ``cycle_format="fastsim"`` also writes the cycle in FASTSim's CSV. ``figure_process``
    (a :class:`figure_process.FigureProcess`): the figures are drawn there, handed over
    before the other files are written and waited for after them."""
    kinds = {"profile.png": "result"} if plot else {}
    if plot and result.signal_report is not None:
        kinds["signals.png"] = "signals"
    here = {"result": plot_result, "signals": plot_signals}

    def draw(kind, path):
        if figure_process is not None:
            figure_process.draw(kind, result, path)
        else:
            here[kind](result, path)
    figures = {name: functools.partial(draw, kind) for name, kind in kinds.items()}
    return _write(result, Path(out_dir), summary, cycle, figures, removed, cycle_format, handed=figure_process)


def write_filter_outputs(fr, out_dir: Path, plot: bool = True, summary: dict | None = None,
                         removed: list | None = None, cycle_format: str = "socp") -> list[Path]:
    """The filtered cycle, profile, summary (default ``fr.summary()``), and both figures."""
    figures = {"profile.png": lambda path: plot_result(fr.result, path),
               "filter.png": lambda path: plot_filter(fr, path)} if plot else {}
    if plot and fr.result.signal_report is not None:
        figures["signals.png"] = lambda path: plot_signals(fr.result, path, fr.cycle_route.cycles)
    return _write(fr.result, Path(out_dir), fr.summary() if summary is None else summary,
                  (fr.filtered.time_s, fr.filtered.speed_mps), figures, removed, cycle_format)


def _holds_a_run(out_dir: Path) -> bool:
    """Whether the folder's summary.json is one socp wrote: only then are the files it
    names taken for socp's (a user's own profile.png elsewhere is left alone)."""
    try:
        summary = json.loads((out_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return False
    return isinstance(summary, dict) and ("produced_by" in summary or {"converged", "iterations"} <= set(summary))


def cycle_columns(result: Result, t: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
    """The 1 Hz cycle's columns: time, speed, the distance travelled (the trapezoid of the
    speed, as a simulator integrates it) and the route's grade under the bus there."""
    route = result.grid.route
    distance = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    return {"time_s": t, "speed_kmh": v * 3.6, "distance_m": distance,
            "grade_percent": route.grade_at(route.stop_positions_m[0] + distance)}


def _write(result: Result, out_dir: Path, summary, cycle, figures: dict, removed: list | None,
           cycle_format: str = "socp", handed=None) -> list[Path]:
    """The run's files; ``figures`` (name: a callable of the path) are called first where
    they hand their figure to the figure process ``handed`` (whose ``wait`` ends the
    writing), else last."""
    if cycle_format not in CYCLE_FORMATS:
        raise InputError(f"cycle format must be one of {', '.join(CYCLE_FORMATS)}, got {cycle_format!r}")
    signals = result.signal_report
    charging = charging_table(result.grid, result.vehicle, result.optimum)  # None without a charger
    writes = ("profile.csv", "cycle.csv", "summary.json", *figures) + (
        (FASTSIM_FILE, FASTSIM2_FILE) if cycle_format == "fastsim" else ()) + (("signals.csv",) if signals else ()) + (
        ("charging.csv",) if charging is not None else ())
    stale = [out_dir / name for name in RUN_FILES if name not in writes and (out_dir / name).exists()]
    stale = stale if _holds_a_run(out_dir) else []
    for path in stale:  # first, so that a failed write cannot leave two runs side by side
        path.unlink()
    if removed is not None:
        removed += stale
    if handed is not None:  # drawn by the other process while this one writes the rest
        for name, hand_over in figures.items():
            hand_over(out_dir / name)
    written = []
    path = out_dir / "profile.csv"
    write_text(path, csv_text(result.profile_table()))
    written.append(path)
    # on a timetable (with signals: their timings are on its clock) the bus keeps it
    t, v = cycle if cycle is not None else time_cycle(result.grid, result.speed_mps,
                                                     keep_schedule=result.grid.route.keeps_timetable)
    cols = cycle_columns(result, t, v)
    path = out_dir / "cycle.csv"
    write_text(path, csv_text(cols, fmt="{:.4f}").replace(".0000,", ","))
    written.append(path)
    if cycle_format == "fastsim":  # FASTSim 3's cycle CSV, and FASTSim 2's beside it (fastsim.py)
        for name, text in ((FASTSIM_FILE, fastsim_cycle_csv), (FASTSIM2_FILE, fastsim2_cycle_csv)):
            write_text(out_dir / name, text(t, v, cols["grade_percent"]))
            written.append(out_dir / name)
    if signals:
        path = out_dir / "signals.csv"
        rows = [dataclasses.asdict(r) for r in signals.signals]
        write_text(path, csv_text({k: np.array([r[k] for r in rows]) for k in rows[0]}))
        written.append(path)
    if charging is not None:  # a row per charger: its grid energy, what reached the battery
        path = out_dir / "charging.csv"
        write_text(path, csv_text(charging))
        written.append(path)
    path = out_dir / "summary.json"
    write_text(path, summary_json(result, summary) + "\n")
    written.append(path)
    for name, draw in figures.items():
        if handed is None:
            draw(out_dir / name)
        written.append(out_dir / name)
    if handed is not None and figures:
        handed.wait()
    return written


__all__ = ["CYCLE_FORMATS", "RUN_FILES", "SWEEP_FILES", "cycle_columns", "write_filter_outputs",
           "write_outputs"]
