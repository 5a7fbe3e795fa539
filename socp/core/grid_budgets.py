"""Budgets the road allows but a grid does not: refine the grid there, or say which ds would.

The grid's minimum time of an interval (``minimum_time.minimum_time_profile``: node forces
widened over each segment, constant acceleration per segment, each segment's lowest speed
limit) is conservative against the road's own (``road_time``), by up to ~2 % at ds 5 m.
A budget between the two is met on a finer grid: :func:`grid_for_budgets` refines exactly
those intervals (halving their spacing until the grid's minimum leaves a quarter of the gap
to the road's free) and says so; :func:`finer_ds` names the spacing for a refusal.
"""

from __future__ import annotations

import numpy as np

from ..model import Grid, Route, Vehicle, make_grid
from .minimum_time import minimum_time_profile
from .road_time import ROAD_STEP_M, road_minimum_times_s

# Finest spacing a refinement goes to (a budget the road allows only by less than what
# this grid still loses is refused, with both figures)
MIN_REFINED_DS_M = 0.1
# Of the gap between the budget and the road's minimum, the share a refined grid's minimum
# must leave free (so that the first reference and the optimiser have room to move)
GAP_SHARE_FREE = 0.25


def _grid_minimum_s(route: Route, vehicle: Vehicle, ds: float, interval_ds: np.ndarray) -> np.ndarray:
    return minimum_time_profile(make_grid(route, ds, interval_ds), vehicle)[1]


def _own_budgets_short(grid: Grid, t_min: np.ndarray) -> np.ndarray:
    own = np.isfinite(grid.route.budget_s)
    return np.flatnonzero(own & np.isfinite(t_min) & (grid.budget_s < t_min))


def finer_ds(route: Route, vehicle: Vehicle, ds: float, intervals, road_s: np.ndarray) -> np.ndarray:
    """Per interval of ``intervals`` (whose budget the road's minimum ``road_s`` meets): the
    spacing, ``ds`` halved as often as needed, at which the grid's minimum time leaves
    ``GAP_SHARE_FREE`` of the gap to the road free; NaN where none down to
    ``MIN_REFINED_DS_M`` does. Returns an array over all intervals (NaN elsewhere)."""
    out = np.full(route.n_intervals, np.nan)
    todo = [int(j) for j in intervals]
    step = float(ds)
    want = route.budget_s - GAP_SHARE_FREE * (route.budget_s - road_s)
    while todo and step / 2 >= MIN_REFINED_DS_M:
        step /= 2
        trial = out.copy()
        trial[todo] = step
        t_min = _grid_minimum_s(route, vehicle, ds, trial)
        met = [j for j in todo if t_min[j] <= want[j]]
        out[met] = step
        todo = [j for j in todo if j not in met]
    return out


def grid_for_budgets(route: Route, vehicle: Vehicle, ds: float) -> tuple[Grid, list[str]]:
    """The grid at ``ds``, refined in every interval whose budget its minimum time misses
    but the road's meets; with a note for each refined interval. Intervals the road itself
    cannot drive in their budget are left for ``check_schedule`` to refuse."""
    grid = make_grid(route, ds)
    _, t_min = minimum_time_profile(grid, vehicle)
    short = _own_budgets_short(grid, t_min)
    if not short.size:
        return grid, []
    road = road_minimum_times_s(route, vehicle, short)
    fixable = [int(j) for j in short if road[j] <= route.budget_s[j]]
    if not fixable:
        return grid, []
    steps = finer_ds(route, vehicle, ds, fixable, road)
    if np.all(np.isnan(steps)):
        return grid, []
    refined = make_grid(route, ds, steps)
    notes = [f"{route.interval_name(j)} solved at ds {steps[j]:g} m: its budget {route.budget_s[j]:.2f} s is below "
             f"the ds {ds:g} m grid's minimum time {t_min[j]:.2f} s (a grid's conservatism) but above the road's, "
             f"{road[j]:.2f} s (exact limits at the route's grade, {ROAD_STEP_M:g} m steps)"
             for j in fixable if np.isfinite(steps[j])]
    return refined, notes


def refusal_words(grid: Grid, vehicle: Vehicle, j: int, grid_min_s: float) -> tuple[str, float]:
    """What a refusal of interval ``j``'s budget says, and the road's minimum time: that
    minimum when it misses the budget too (a fact of the road), else the grid's figure as
    the grid's and the ds that meets it."""
    route = grid.route
    road = road_minimum_times_s(route, vehicle, [j])
    budget = float(route.budget_s[j])
    if road[j] > budget:
        return (f"the minimum achievable time is {road[j]:.2f} s (on the road: exact limits at the route's grade, "
                f"{ROAD_STEP_M:g} m steps; this grid's: {grid_min_s:.2f} s)"), float(road[j])
    ds = float(np.max(grid.ds_m[grid.interval == j]))
    step = finer_ds(route, vehicle, ds, [j], road)[j]
    finer = (f"a ds of {step:.3g} m there meets it" if np.isfinite(step)
             else f"no grid down to ds {MIN_REFINED_DS_M:g} m meets it")
    return (f"the minimum time on this grid (ds {ds:.3g} m) is {grid_min_s:.2f} s, a grid's conservatism: the road "
            f"allows {road[j]:.2f} s (exact limits at the route's grade, {ROAD_STEP_M:g} m steps) and {finer}"), float(road[j])
