"""What an infeasibility message adds at the command line: the option that gets past it,
and whether the grid rather than the vehicle may be the cause."""

from __future__ import annotations

import math

import numpy as np

# Above this spacing, or with fewer segments on an interval, the grid costs real time: its
# speed limits are the lowest over each segment and an interval's accelerations are coarse.
COARSE_DS_M = 20.0
FEW_SEGMENTS = 5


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
    it cannot climb), and a coarse grid is named as a possible cause."""
    hints = []
    intervals = getattr(exc, "intervals", None)
    if stretch and intervals and all(math.isfinite(d.get("min_time_s", math.nan)) for d in intervals):
        hints.append("--stretch relaxes such budgets to the vehicle's minimum time plus 1 %")
    if route is not None:
        hint = _grid_hint(exc, ds, route)
        if hint:
            hints.append(hint)
    if hints:
        exc.args = ("; ".join([str(exc), *hints]),)
    return exc


__all__ = ["COARSE_DS_M", "FEW_SEGMENTS", "add_hints"]
