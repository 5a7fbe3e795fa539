"""What a message of the package adds at the command line: the flag that sets the
parameter an error names (the lower layers name no flag), the option that gets past an
infeasibility, and whether the grid rather than the vehicle may be the cause."""

from __future__ import annotations

import math

import numpy as np

# Above this spacing, or with fewer segments on an interval, the grid costs real time: its
# speed limits are the lowest over each segment and an interval's accelerations are coarse.
COARSE_DS_M = 20.0
FEW_SEGMENTS = 5
# the Python parameter an error's ``option`` names -> the flag that sets it
FLAGS = {"stop_positions_m": "--stops", "dwell_s": "--dwell-s", "min_charger": "--min-charger"}


def name_flag(exc):
    """``exc`` (a SocpError) with the flag of its ``option`` added to its message, in place."""
    flag = FLAGS.get(getattr(exc, "option", None))
    if flag and flag not in str(exc):
        exc.args = (f"{exc} ({flag})",)
    return exc


def _grid_hint(exc, ds: float, route) -> str | None:
    lengths = np.diff(route.stop_positions_m)
    segments = np.maximum(2, np.ceil(lengths / ds - 1e-9)).astype(int)  # as make_grid splits them
    info = getattr(exc, "intervals", None) or []
    if info and all("road_min_time_s" in d and d["road_min_time_s"] > d["budget_s"] for d in info):
        return None  # the road itself refuses these budgets (core/road_time.py): no grid is the cause
    named = [d["interval"] for d in info]
    j = min(named or range(lengths.size), key=lambda i: segments[i])
    if ds <= COARSE_DS_M and segments[j] >= FEW_SEGMENTS:
        return None
    return (f"the grid may be the cause: at --ds {ds:g} m {route.interval_name(j)} has {segments[j]} segments, "
            "over which speed limits are taken at their lowest; try a smaller --ds")


def add_hints(exc, ds: float, route=None, stretch: bool = False):
    """``exc`` (an InfeasibleError or ScheduleError) with its message extended in place:
    ``stretch`` suggests ``--stretch`` for budgets the vehicle cannot meet (not for a grade
    it cannot climb), and a coarse grid is named as a possible cause (or as the cause, for a
    traffic signal whose windows a finer grid reaches: ``SignalWindowError.grid_only``)."""
    hints = []
    intervals = getattr(exc, "intervals", None)
    if stretch and intervals and all(math.isfinite(d.get("min_time_s", math.nan)) for d in intervals):
        hints.append("--stretch relaxes such budgets to the vehicle's minimum time plus 1 %")
    if getattr(exc, "grid_only", False):  # a signal's window out of reach on this grid only
        hints.append(f"try a smaller --ds than {ds:g} m")
    if route is not None:
        hint = _grid_hint(exc, ds, route)
        if hint:
            hints.append(hint)
    if hints:
        exc.args = ("; ".join([str(exc), *hints]),)
    return exc


__all__ = ["COARSE_DS_M", "FEW_SEGMENTS", "FLAGS", "add_hints", "name_flag"]
