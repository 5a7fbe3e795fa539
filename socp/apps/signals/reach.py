"""When a bus can pass each traffic signal: the minimum driving time of every piece of road
between two consecutive marks of an interval (its stops and the signals inside), for each
way of meeting the piece's ends (passing a signal, or standing at it in a halt).

The bounds come from the vehicle's fastest profile (``core.reference.fastest_times_s``:
traction and deceleration limits, speed limits) with standstills at the piece's halted ends only;
any profile that stands there (and perhaps elsewhere) is no faster at any point, so each
piece's time is a true lower bound for the grid it is computed on. The slowest profile is
not bounded below (a bus may crawl): the latest passing times come from the deadlines.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.minimum_time import fastest_times_s
from ...model import Route, Vehicle, make_grid


@dataclass(frozen=True, eq=False)
class Reach:
    """Piece times of a plan-free route with signals on a grid of spacing ``ds_m``.

    ``before_s[i, p, h]``: minimum time from the mark before signal i (its interval's start
    stop, or signal i - 1) to signal i, standing at that mark (``p`` = 1; always at a stop)
    or passing it, and standing at signal i (``h`` = 1) or passing it. ``after_s[i, h]``:
    from signal i to its interval's end stop (used for the last signal of an interval)."""

    route: Route
    ds_m: float
    interval: np.ndarray  # (n,) the interval each signal lies in
    first: np.ndarray  # (n,) bool: the first signal of its interval
    last: np.ndarray  # (n,) bool: the last signal of its interval
    depart_s: np.ndarray  # (n_intervals,) when the bus leaves each interval's start stop
    deadline_s: np.ndarray  # (n_intervals,) when it must be at the interval's end stop
    before_s: np.ndarray  # (n, 2, 2)
    after_s: np.ndarray  # (n, 2)


def _piece_s(times_s: np.ndarray, a, b):
    """Time from node ``a`` to node ``b`` along a fastest profile's arrival times; inf where the
    profile cannot get to ``b`` (past a node it cannot move off: inf - inf is no time)."""
    t_b = times_s[b]
    return np.where(np.isfinite(t_b), t_b - np.where(np.isfinite(t_b), times_s[a], 0.0), np.inf)


def reach(route: Route, vehicle: Vehicle, ds: float) -> Reach:
    """The piece times of ``route`` (plan-free, with signals) on the grid of spacing ``ds``."""
    grid = make_grid(route, ds)
    n = grid.signal_nodes
    m = n.size
    j_of = route.signal_interval()
    first = np.ones(m, bool)
    first[1:] = j_of[1:] != j_of[:-1]
    last = np.ones(m, bool)
    last[:-1] = j_of[:-1] != j_of[1:]
    start, end = grid.stop_nodes[j_of], grid.stop_nodes[j_of + 1]
    prev = np.where(first, start, np.concatenate([[0], n[:-1]]))

    passing = fastest_times_s(grid, vehicle, np.zeros(0, np.int64))
    everywhere = fastest_times_s(grid, vehicle, n)
    before = np.empty((m, 2, 2))
    after = np.empty((m, 2))
    # standing at neither end, both ends (a standstill at either end cuts the profile
    # there, so the others' standstills do not reach this piece)
    before[:, 0, 0] = _piece_s(passing, prev, n)
    before[:, 1, 1] = _piece_s(everywhere, prev, n)
    after[:, 0] = _piece_s(passing, n, end)
    after[:, 1] = _piece_s(everywhere, n, end)
    for i in range(m):  # standing at signal i alone: the pieces on either side of it
        alone = fastest_times_s(grid, vehicle, n[i:i + 1])
        before[i, 0, 1] = _piece_s(alone, prev[i], n[i])
        if not last[i]:
            before[i + 1, 1, 0] = _piece_s(alone, n[i], n[i + 1])
    before[first, 1, :] = before[first, 0, :]  # a stop is always stood at: both profiles stand there
    depart = route.timetable_departures_s()[:-1]
    return Reach(route=route, ds_m=float(np.mean(grid.ds_m)), interval=j_of, first=first, last=last,
                 depart_s=depart, deadline_s=depart + route.budget_s, before_s=before, after_s=after)


__all__ = ["Reach", "reach"]
