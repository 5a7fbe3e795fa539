"""The files ``socp run`` and ``socp filter`` write into their output folder, each atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.result import Result, time_cycle
from .atomic import write_text
from .plots import plot_filter, plot_result
from .report import csv_text, summary_json


def write_outputs(result: Result, out_dir: Path, plot: bool = True, summary: dict | None = None,
                  cycle: tuple[np.ndarray, np.ndarray] | None = None) -> list[Path]:
    """Profile CSV, 1 Hz cycle CSV, summary JSON (and figure)."""
    out_dir = Path(out_dir)
    written = []
    path = out_dir / "profile.csv"
    write_text(path, csv_text(result.profile_table()))
    written.append(path)
    t, v = cycle if cycle is not None else time_cycle(result.grid, result.speed_mps)
    path = out_dir / "cycle.csv"
    write_text(path, csv_text({"time_s": t, "speed_kmh": v * 3.6}, fmt="{:.4f}").replace(".0000,", ","))
    written.append(path)
    path = out_dir / "summary.json"
    write_text(path, summary_json(result, summary) + "\n")
    written.append(path)
    if plot:
        path = out_dir / "profile.png"
        plot_result(result, path)
        written.append(path)
    return written


def write_filter_outputs(fr, out_dir: Path, plot: bool = True) -> list[Path]:
    """The filtered cycle, profile, summary, and both figures."""
    out_dir = Path(out_dir)
    written = write_outputs(fr.result, out_dir, plot=plot, summary=fr.summary(),
                            cycle=(fr.filtered.time_s, fr.filtered.speed_mps))
    if plot:
        path = out_dir / "filter.png"
        plot_filter(fr, path)
        written.append(path)
    return written


__all__ = ["write_filter_outputs", "write_outputs"]
