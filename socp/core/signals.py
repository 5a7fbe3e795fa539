"""Traffic signals on the solving path (docs/method.md, section 9): when a profile passes
each signal on its timetable, the table of how it met them, and the first reference for a
chosen plan. Once each signal's window is chosen, passing in it is two linear rows of the
convex problem (``assemble.scp_problem.signal_rows``); the choice itself, a search over full
solves, is an application (``socp/apps/signals/``).
"""

from __future__ import annotations

import numpy as np

from ..model import Grid
from ..model.physics import segment_times_s
from .reference import timed_profile
from .result import Result, node_times_s, schedule_dwell_s
from .signal_report import SignalRow


def objective_mj(result: Result) -> float:
    return float(result.history[-1].objective_mj)


def _timetable(grid: Grid, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Arrival at every node on the timetable, and how long the bus stands there."""
    stop_dwell = schedule_dwell_s(grid, v)
    standing = np.zeros(grid.n_nodes)
    standing[grid.stop_nodes] = stop_dwell
    return node_times_s(grid, v, stop_dwell), standing


def passing_times_s(grid: Grid, v: np.ndarray, positions_m: np.ndarray | None = None) -> np.ndarray:
    """When the bus passes each signal of the grid's route on its timetable (a halted
    signal: when it leaves), or each of ``positions_m`` (interpolated between nodes)."""
    t, standing = _timetable(grid, v)
    if positions_m is not None:
        return np.interp(positions_m, grid.positions_m, t)
    n = grid.signal_nodes
    return t[n] + standing[n]


def timed_reference(grid: Grid, free: Result, aim_s: np.ndarray) -> np.ndarray:
    """A first reference on the planned ``grid``: the free optimum's speeds, scaled piece by
    piece (stop or signal to the next; :func:`.reference.timed_profile`, within the speed
    limits and drivable) so that the bus passes each passing signal at its aimed time and
    every interval keeps its budget. The earliest-passing rows are tangents
    taken at the reference (``assemble.problem.SignalSpec``), exact there: a reference on
    time keeps the first convex problem feasible where the free optimum, far too early,
    would not."""
    route = grid.route
    v = np.interp(grid.positions_m, free.distance_m, free.speed_mps)
    v = np.maximum(v, 0.1)  # a node that stands in ``free`` (a stop there, not here) moves slowly
    v[grid.is_stop] = 0.0
    dt = segment_times_s(grid, v)
    cum = np.concatenate([[0.0], np.cumsum(dt)])
    depart = route.timetable_departures_s()
    windows = route.signal_windows_s()
    passing = np.flatnonzero(np.isfinite(windows[:, 0])) if windows.size else np.zeros(0, dtype=np.int64)
    pieces = []
    for j in range(grid.n_intervals):
        first, last = grid.stop_nodes[j], grid.stop_nodes[j + 1]
        inside = [i for i in passing if first < grid.signal_nodes[i] < last]
        marks = [first] + [int(grid.signal_nodes[i]) for i in inside] + [last]
        times = [depart[j]] + [aim_s[i] for i in inside]
        free_last = cum[last] - cum[marks[-2]]
        times.append(min(depart[j] + route.budget_s[j], max(times[-1], 0.0) + free_last))
        for (k0, k1), (t0, t1) in zip(zip(marks[:-1], marks[1:]), zip(times[:-1], times[1:])):
            want, have = t1 - t0, cum[k1] - cum[k0]
            if want > 0 and np.isfinite(have) and have > 0:
                pieces.append((k0, k1, want))
    return timed_profile(grid, free.vehicle, v, pieces)


def signal_table(grid: Grid, v: np.ndarray) -> list[SignalRow]:
    """Per signal: its window under the plan, when the bus passes (or leaves), its speed
    there, whether it stopped and for how long, and how far outside green it is (0)."""
    route = grid.route
    sig, plan = route.signals, route.signal_plan
    arrival, wait = _timetable(grid, v)
    t = arrival[grid.signal_nodes] + wait[grid.signal_nodes]  # passing_times_s
    rows = []
    for i in range(sig.n):
        n = plan.window[i] if plan is not None else sig.window_at(i, t[i])
        a, b = sig.window(i, n)
        halted = bool(plan is not None and plan.halt[i])
        rows.append(SignalRow(
            signal=i + 1, position_m=float(sig.position_m[i]), window=int(n), green_from_s=a, green_to_s=b,
            passing_time_s=float(t[i]), speed_kmh=float(v[grid.signal_nodes[i]] * 3.6), stopped=halted,
            wait_s=float(wait[grid.signal_nodes[i]]) if halted else 0.0, outside_green_s=float(sig.outside_s(i, t[i]))))
    return rows


__all__ = ["objective_mj", "passing_times_s", "signal_table", "timed_reference"]
