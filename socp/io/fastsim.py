"""The filtered 1 Hz cycle in the CSV columns FASTSim reads (``--cycle-format fastsim``).

FASTSim 3 (the ``fastsim`` package, 3.0 and 3.1) reads a cycle CSV row by row into its
``CycleElement``: ``time_seconds``, ``speed_meters_per_second``, ``grade`` (a fraction, not
per cent), and optional charging power, ambient temperature and solar load; an unknown
column (FASTSim 2's ``cycRoadType``) is an error. Distance and elevation are not columns it
takes from a CSV: ``Cycle.init`` integrates them itself (trapezoid of the speed, grade over
that distance, from a default initial elevation). FASTSim 2 reads
``cycSecs,cycMps,cycGrade,cycRoadType``; that file is written beside, under another name.
"""

from __future__ import annotations

import numpy as np

from .report import csv_text

from .file_names import FASTSIM2_FILE, FASTSIM_FILE  # noqa: F401 - named here as before
FASTSIM_COLUMNS = ("time_seconds", "speed_meters_per_second", "grade")
FASTSIM2_COLUMNS = ("cycSecs", "cycMps", "cycGrade", "cycRoadType")


def fastsim_cycle_csv(time_s: np.ndarray, speed_mps: np.ndarray, grade_percent: np.ndarray) -> str:
    """FASTSim 3's cycle CSV: time (s), speed (m/s), grade as a fraction."""
    return csv_text(dict(zip(FASTSIM_COLUMNS, (time_s, speed_mps, np.asarray(grade_percent) / 100.0))),
                    fmt="{:.9g}")


def fastsim2_cycle_csv(time_s: np.ndarray, speed_mps: np.ndarray, grade_percent: np.ndarray) -> str:
    """FASTSim 2's cycle CSV: the same columns under its names, road type 0."""
    return csv_text(dict(zip(FASTSIM2_COLUMNS, (time_s, speed_mps, np.asarray(grade_percent) / 100.0,
                                                np.zeros(np.size(time_s), dtype=int)))), fmt="{:.9g}")


__all__ = ["FASTSIM2_COLUMNS", "FASTSIM2_FILE", "FASTSIM_COLUMNS", "FASTSIM_FILE", "fastsim2_cycle_csv",
           "fastsim_cycle_csv"]
