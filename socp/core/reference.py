"""The schedule check and the automatic initial reference speed, on the fastest profiles
of ``minimum_time.py``."""

from __future__ import annotations

import numpy as np

from ..model import Grid, Vehicle
from ..model.physics import segment_times_s

from ..errors import ScheduleError
from .grid_budgets import refusal_words
# the fastest profiles live in minimum_time.py; imported here for the solver's callers too
from .minimum_time import (decel_cap, fastest_times_s, fastest_z, interval_times_s, minimum_time_profile,
                           speeds_and_stalled, traction)

# Driving styles tried for the reference, (acceleration, deceleration) in m/s^2, gentlest
# first; the first that still meets an interval's budget is used there. A gentle driver,
# like the recorded runs of the paper, gives tangents near the optimum.
REFERENCE_STYLES_MPS2 = ((0.7, 0.8), (1.0, 1.2), (np.inf, np.inf))


def check_schedule(grid: Grid, vehicle: Vehicle) -> np.ndarray:
    """Raise :class:`ScheduleError` naming every interval whose budget is too short.

    Returns the minimum time per interval."""
    _, t_min = minimum_time_profile(grid, vehicle)
    # an interval without a budget of its own (its grid budget the bound of the arrive-by
    # times) is judged by those below, unless it cannot be driven at all
    own = np.isfinite(grid.route.budget_s) | ~np.isfinite(t_min)
    bad = np.flatnonzero((grid.budget_s < t_min) & own)
    if bad.size:
        stops = grid.route.stop_positions_m
        info = [
            {"interval": int(j), "from_m": float(stops[j]), "to_m": float(stops[j + 1]),
             "budget_s": float(grid.budget_s[j]), "min_time_s": float(t_min[j])}
            for j in bad
        ]
        parts = []
        for d in info[:5]:
            if np.isfinite(d["min_time_s"]):
                what, d["road_min_time_s"] = refusal_words(grid, vehicle, d["interval"], d["min_time_s"])
            else:
                what = "the vehicle cannot climb it (grade too steep for its traction)"
            parts.append(f"{grid.route.interval_name(d['interval'])}: budget {d['budget_s']:.2f} s, {what}")
        more = f" (and {len(info) - 5} more)" if len(info) > 5 else ""
        raise ScheduleError("time budget infeasible: " + "; ".join(parts) + more, info)
    _check_arrive_by(grid, t_min)
    return t_min


def _check_arrive_by(grid: Grid, t_min: np.ndarray) -> None:
    """Raise :class:`ScheduleError` naming every stop whose ``arrive_by_s`` lies before the
    earliest arrival there: the minimum driving times of the intervals before it and the
    dwells of the stops between."""
    if grid.drive_by_s is None:
        return
    route = grid.route
    earliest_drive = np.concatenate([[0.0], np.cumsum(t_min)])
    bad = np.flatnonzero(np.isfinite(grid.drive_by_s) & (earliest_drive > grid.drive_by_s))
    if not bad.size:
        return
    dwell_between = route.arrive_by_s - route.arrive_by_driving_s()
    info = [{"stop": int(k), "interval": int(k) - 1, "position_m": float(route.stop_positions_m[k]),
             "arrive_by_s": float(grid.drive_by_s[k] + dwell_between[k]),
             "earliest_s": float(earliest_drive[k] + dwell_between[k])} for k in bad]
    parts = [f"stop {d['stop']} ({d['position_m']:g} m): arrive_by_s {d['arrive_by_s']:.2f} s, the earliest arrival is "
             f"{d['earliest_s']:.2f} s (minimum driving times and the dwells before it)" for d in info[:5]]
    more = f" (and {len(info) - 5} more)" if len(info) > 5 else ""
    raise ScheduleError("arrive-by time infeasible: " + "; ".join(parts) + more, info)


def reference_budgets_s(grid: Grid, t_min: np.ndarray) -> np.ndarray:
    """Per interval, a time for the initial reference to take that meets the route's
    budgets and every arrive-by row at once: the arrive-by times' driving time shared out
    over the intervals before each arrive-by stop in proportion to their minimum times, at one
    pace per stretch between two such stops, the slowest that still leaves every later
    stretch its minimum times (a taut string over the cumulative deadlines), and never more
    than an interval's own budget. Without arrive-by rows: the budgets."""
    budget = grid.budget_s.astype(float).copy()
    if grid.drive_by_s is None or not np.any(np.isfinite(grid.drive_by_s)):
        return budget
    t_min = np.where(np.isfinite(t_min), t_min, budget)
    cum_min = np.concatenate([[0.0], np.cumsum(t_min)])
    stops = np.flatnonzero(np.isfinite(grid.drive_by_s))
    used, start = 0.0, 0  # driving time given out so far, first stop of the current stretch
    for q, k in enumerate(stops):
        # the pace of stretch start..k: the smallest over the later arrive-by stops of the
        # time left there per second of minimum time
        later = stops[q:]
        pace = np.min((grid.drive_by_s[later] - used) / np.maximum(cum_min[later] - cum_min[start], 1e-12))
        pace = max(float(pace), 1.0)
        share = np.minimum(pace * t_min[start:k], budget[start:k])
        budget[start:k] = share
        used += float(share.sum())
        start = k
    return budget


def retimed_speeds(v: np.ndarray, v_max: np.ndarray, ds_m: np.ndarray, want_s: float, steps: int = 60) -> np.ndarray:
    """The inner node speeds of a piece of profile (node speeds ``v`` over segments ``ds_m``,
    its two end speeds kept) that take ``want_s`` to drive: ``min(f v, v_max)`` with the scale
    ``f`` found by bisection. A plain ``f v`` would take a bus cruising at its limit above it
    when the piece must be driven faster; where even the limit all along is too slow, the
    limit is returned."""
    def drive_time(f: float) -> float:
        u = v.astype(float).copy()
        u[1:-1] = np.minimum(f * v[1:-1], v_max[1:-1])
        with np.errstate(divide="ignore"):
            return float(np.sum(2.0 * ds_m / (u[:-1] + u[1:])))

    if v.size < 3 or not want_s > 0:
        return v[1:-1].copy()
    lo = hi = 1.0  # drive_time(lo) >= want_s >= drive_time(hi): it falls as f grows
    if drive_time(1.0) > want_s:
        while drive_time(hi) > want_s:
            if np.all(hi * v[1:-1] >= v_max[1:-1]):  # at the limit everywhere: as fast as it may go
                return v_max[1:-1].copy()
            lo, hi = hi, 2.0 * hi
    else:
        while drive_time(lo) < want_s and lo > 1e-6:
            lo, hi = 0.5 * lo, lo
    for _ in range(steps):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if drive_time(mid) > want_s else (lo, mid)
    return np.minimum(hi * v[1:-1], v_max[1:-1])


def drivable_under(grid: Grid, vehicle: Vehicle, v: np.ndarray) -> np.ndarray:
    """The fastest profile the vehicle drives under node speeds ``v`` and the speed limits:
    accelerating at its traction limit, braking at its deceleration limit where ``v`` falls
    faster. A profile shaped by hand (scaled piece by piece to given times) jumps where two
    pieces meet; the reference column and the first tangents need one the bus can drive."""
    z_cap = decel_cap(grid, vehicle.decel_max_mps2, np.minimum(v, grid.v_max_mps) ** 2)
    u, stalled = speeds_and_stalled(fastest_z(grid, vehicle, z_cap))
    return np.where(stalled, np.minimum(v, grid.v_max_mps), u)  # where it cannot move, check_schedule has said so


def timed_profile(grid: Grid, vehicle: Vehicle, v: np.ndarray, pieces, passes: int = 4) -> np.ndarray:
    """Node speeds shaped like ``v`` that drive each piece ``(k0, k1, want_s)`` (node k0 to
    node k1) in its wanted time, within the speed limits and drivable: each piece scaled
    (:func:`retimed_speeds`), the whole made drivable (:func:`drivable_under`, slower where
    two pieces meet), then each piece aimed faster by what that cost it, a few times."""
    out, aims = v.astype(float).copy(), [want for _, _, want in pieces]
    u = drivable_under(grid, vehicle, out)
    for _ in range(passes):
        for (k0, k1, _), aim in zip(pieces, aims):
            out[k0 + 1:k1] = retimed_speeds(v[k0:k1 + 1], grid.v_max_mps[k0:k1 + 1], grid.ds_m[k0:k1], aim)
        u = drivable_under(grid, vehicle, out)
        cum = np.concatenate([[0.0], np.cumsum(segment_times_s(grid, u))])
        late = [cum[k1] - cum[k0] - want for k0, k1, want in pieces]
        if not late or max(late) < 1e-3:  # s: far inside any budget's rounding
            break
        aims = [aim - max(lag, 0.0) for aim, lag in zip(aims, late)]
    return u


def initial_reference(grid: Grid, vehicle: Vehicle, min_time_s: np.ndarray | None = None,
                      bisection_steps: int = 30) -> np.ndarray:
    """A drivable node-speed profile that meets every budget: accelerate at the traction
    limit up to a cruise cap, brake gently before stops and speed-limit drops; the cap of each interval is the
    lowest that meets its budget (bisection, all intervals at once). ``min_time_s``: the
    result of :func:`check_schedule` when the caller has already run it."""
    if min_time_s is None:
        min_time_s = check_schedule(grid, vehicle)
    if grid.drive_by_s is not None:  # the arrive-by rows shared out over their intervals
        import dataclasses

        grid = dataclasses.replace(grid, budget_s=reference_budgets_s(grid, min_time_s))
    j_node = np.concatenate([grid.interval, [grid.n_intervals - 1]])
    vmax2 = grid.v_max_mps**2
    styles = [(a, min(d, vehicle.decel_max_mps2)) for a, d in REFERENCE_STYLES_MPS2]
    caps = np.stack([decel_cap(grid, d, vmax2) for _, d in styles])
    chosen = np.full(grid.n_intervals, -1)
    limits = traction(grid, vehicle)  # once for the ~60 profiles below
    for i, (accel, _) in enumerate(styles):
        v_fast, _ = speeds_and_stalled(fastest_z(grid, vehicle, caps[i], accel, limits))
        ok = (interval_times_s(grid, v_fast) <= grid.budget_s) & (chosen < 0)
        chosen[ok] = i
    chosen[chosen < 0] = len(styles) - 1  # the vehicle's own limits: t_min <= budget was checked
    node_style = chosen[j_node]
    base_cap = caps[node_style, np.arange(grid.n_nodes)]
    def drive(cruise):
        v = np.zeros(grid.n_nodes)
        for i in np.unique(node_style):  # one pass per style in use, each kept on its intervals
            vi, _ = speeds_and_stalled(fastest_z(grid, vehicle, np.minimum(base_cap, cruise[j_node] ** 2), styles[i][0],
                                                 limits))
            v = np.where(node_style == i, vi, v)
        return v

    lo = np.zeros(grid.n_intervals)
    hi = np.full(grid.n_intervals, float(np.max(grid.v_max_mps)))
    for _ in range(bisection_steps):
        mid = 0.5 * (lo + hi)
        fast_enough = interval_times_s(grid, drive(mid)) <= grid.budget_s
        hi = np.where(fast_enough, mid, hi)
        lo = np.where(fast_enough, lo, mid)
    return drive(hi)
