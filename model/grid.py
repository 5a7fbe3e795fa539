"""The distance grid the problem is solved on (docs/method.md, section 4).

Nodes ``s_0 < ... < s_N``; every stop is a node. Interval j is split into
``max(2, ceil(L_j / ds))`` equal segments, so each interval has at least one node where
the vehicle moves. Traffic signals are nodes too (the moment the bus passes one is a sum
of segment times): an interval holding signals is split at them, each piece into
``max(1, ceil(L / ds))`` equal segments. Speed limits are made conservative on each segment: a segment takes
the lowest ``v_max`` (highest ``v_min``) found anywhere on it, and a node the tighter of
its two segments. Because the speed is monotone on a segment (constant force), limits at
the nodes then hold on the whole segment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .route import Route, SegmentGrades


# About 19 KiB of solver memory per node (1.86 GiB measured at 100 424 nodes): beyond this a
# grid would not fit a 24 GiB machine.
MAX_NODES = 1_000_000


@dataclass(frozen=True, eq=False)
class Grid:
    s_m: np.ndarray  # (N+1,) node positions from the first stop
    ds_m: np.ndarray  # (N,) segment lengths
    is_stop: np.ndarray  # (N+1,) bool
    stop_nodes: np.ndarray  # (n_stops,) node index of each stop
    interval: np.ndarray  # (N,) interval index of each segment
    v_max_mps: np.ndarray  # (N+1,) at nodes (0 at stops)
    v_min_mps: np.ndarray  # (N+1,) at nodes (0 at stops)
    grades: SegmentGrades  # the route's grade at the nodes and over each segment
    payload_kg: np.ndarray  # (N,) on board over each segment (the route's per interval)
    # (n_intervals,) the route's budgets; where an interval has none, the bound its arrive-by
    # times imply (Route.budget_bound_s): finite always
    budget_s: np.ndarray
    dwell_s: np.ndarray  # (n_stops,)
    route: Route
    signal_nodes: np.ndarray = None  # (n_signals,) node of each signal (a halted one: its stop)
    # (n_stops,) most driving time from the first stop's departure to each stop that its
    # arrive_by_s leaves (Route.arrive_by_driving_s), NaN: none; None: the route has none
    drive_by_s: np.ndarray | None = None

    @property
    def n_nodes(self) -> int:
        return self.s_m.size

    @property
    def n_segments(self) -> int:
        return self.ds_m.size

    @property
    def n_intervals(self) -> int:
        return self.budget_s.size

    @property
    def positions_m(self) -> np.ndarray:
        """Node positions on the route's own distance axis (the first stop need not be 0)."""
        return self.s_m + self.route.stop_positions_m[0]

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1])

    @property
    def node_weights_m(self) -> np.ndarray:
        """Trapezoidal distance weights of the nodes (sum = route length): eq. (25)'s."""
        w = np.zeros(self.n_nodes)
        w[:-1] += 0.5 * self.ds_m
        w[1:] += 0.5 * self.ds_m
        return w

    def interval_sums(self, per_segment: np.ndarray) -> np.ndarray:
        """Sum of a per-segment quantity (e.g. travel time) over each interval."""
        return np.bincount(self.interval, weights=per_segment, minlength=self.n_intervals)


def _segment_extreme(edges: np.ndarray, positions: np.ndarray, values: np.ndarray, lowest: bool) -> np.ndarray:
    """Min (or max) of a right-continuous step function over each [edges[k], edges[k+1])."""
    inner = positions[(positions > edges[0]) & (positions < edges[-1])]
    pts = np.union1d(edges, inner)  # sorted sub-pieces
    idx = np.clip(np.searchsorted(positions, pts[:-1], side="right") - 1, 0, None)
    piece_values = values[idx]
    starts = np.searchsorted(pts, edges[:-1])
    reduce = np.minimum if lowest else np.maximum
    return reduce.reduceat(piece_values, starts)


def make_grid(route: Route, ds_m: float, interval_ds_m=None) -> Grid:
    """Resample ``route`` onto nodes about ``ds_m`` apart, every stop on a node;
    ``interval_ds_m`` (one per interval, NaN: ``ds_m``) refines some intervals further."""
    if not np.isfinite(ds_m) or ds_m <= 0:
        raise InputError(f"ds must be a positive distance in metres, got {ds_m!r}")
    stops = route.stop_positions_m - route.stop_positions_m[0]
    lengths = np.diff(stops)
    step = np.full(lengths.size, float(ds_m))
    if interval_ds_m is not None:
        own = np.asarray(interval_ds_m, dtype=float)
        if own.shape != step.shape or np.any(own[np.isfinite(own)] <= 0):
            raise InputError(f"interval_ds_m must hold one positive spacing (or NaN) per interval ({step.size})")
        step = np.where(np.isfinite(own), own, step)
    n_seg = np.maximum(2, np.ceil(lengths / step - 1e-9).astype(np.int64))
    if n_seg.sum() + 1 > MAX_NODES:
        raise InputError(f"route '{route.name}': ds {ds_m:g} m gives {int(n_seg.sum()) + 1} nodes; at most {MAX_NODES} "
                         f"(about 19 KiB of solver memory each); use a larger ds")
    signals = np.zeros(0) if route.signals is None else route.signals.position_m - route.stop_positions_m[0]
    inner = signals[~np.isin(signals, stops)]  # a halted signal is a stop already
    if inner.size:
        s, interval, n_seg = _pieces(stops, inner, step)
    else:
        interval = np.repeat(np.arange(lengths.size), n_seg)
        first = np.concatenate(([0], np.cumsum(n_seg)))  # first segment of each interval
        local = np.arange(interval.size) - first[interval]
        step = lengths / n_seg
        s = np.empty(interval.size + 1)
        s[:-1] = stops[interval] + local * step[interval]
        s[-1] = stops[-1]
    return _grid_at(route, s, interval, n_seg, signals)


def grid_on_nodes(route: Route, s_m: np.ndarray) -> Grid:
    """The grid on given node positions ``s_m`` (from the first stop, increasing; every stop
    and signal among them), e.g. a subset of another grid's nodes (a coarse continuation
    level that keeps a fine grid's nodes near the stops)."""
    s = np.asarray(s_m, dtype=float)
    stops = route.stop_positions_m - route.stop_positions_m[0]
    signals = np.zeros(0) if route.signals is None else route.signals.position_m - route.stop_positions_m[0]
    if s.ndim != 1 or s[0] != 0.0 or s[-1] != stops[-1] or np.any(np.diff(s) <= 0):
        raise InputError(f"route '{route.name}': grid nodes must increase from 0 to {stops[-1]:g} m")
    if not np.all(np.isin(stops, s)) or not np.all(np.isin(signals, s)):
        raise InputError(f"route '{route.name}': every stop and signal must be a grid node")
    interval = np.searchsorted(stops, s[:-1], side="right") - 1
    return _grid_at(route, s, interval, np.bincount(interval, minlength=stops.size - 1), signals)


def _grid_at(route: Route, s: np.ndarray, interval: np.ndarray, n_seg: np.ndarray, signals: np.ndarray) -> Grid:
    """The grid on nodes ``s`` (segment ``k`` in interval ``interval[k]``, ``n_seg`` per
    interval): conservative speed limits, grades, budgets."""
    first = np.concatenate(([0], np.cumsum(n_seg)))
    ds = np.diff(s)
    is_stop = np.zeros(s.size, dtype=bool)
    is_stop[first] = True
    abs_s = s + route.stop_positions_m[0]

    seg_vmax = _segment_extreme(abs_s, route.speed_limit_positions_m, route.speed_limit_mps, lowest=True)
    v_max = np.minimum(np.append(seg_vmax, np.inf), np.insert(seg_vmax, 0, np.inf))
    if route.speed_min_mps is not None:
        seg_vmin = _segment_extreme(abs_s, route.speed_min_positions_m, route.speed_min_mps, lowest=False)
        v_min = np.maximum(np.append(seg_vmin, 0.0), np.insert(seg_vmin, 0, 0.0))
    else:
        v_min = np.zeros(s.size)
    v_max[is_stop] = 0.0
    v_min[is_stop] = 0.0
    bad = np.flatnonzero(v_min > v_max + 1e-12)
    if bad.size:
        k = bad[0]
        raise InputError(
            f"route '{route.name}': minimum speed {v_min[k] * 3.6:g} km/h exceeds the speed limit "
            f"{v_max[k] * 3.6:g} km/h at {abs_s[k]:g} m"
        )
    return Grid(
        s_m=s,
        ds_m=ds,
        is_stop=is_stop,
        stop_nodes=first,
        interval=interval,
        v_max_mps=v_max,
        v_min_mps=v_min,
        grades=route.grade_over(abs_s),
        payload_kg=route.payload_kg[interval],
        budget_s=route.budget_bound_s(),
        dwell_s=route.dwell_s.copy(),
        route=route,
        signal_nodes=np.searchsorted(s, signals - 1e-9).astype(np.int64),
        drive_by_s=None if route.arrive_by_s is None else route.arrive_by_driving_s(),
    )


def _pieces(stops: np.ndarray, signals: np.ndarray, step_m: np.ndarray):
    """Node positions with every stop and signal a node (``step_m`` the spacing of each
    interval): (s, interval of each segment, segments per interval)."""
    breaks = np.union1d(stops, signals)
    whole = np.isin(breaks[:-1], stops) & np.isin(breaks[1:], stops)  # an interval without a signal
    piece_ds = step_m[np.searchsorted(stops, breaks[:-1], side="right") - 1]
    per = np.maximum(np.where(whole, 2, 1), np.ceil(np.diff(breaks) / piece_ds - 1e-9).astype(np.int64))
    s = np.concatenate([np.linspace(a, b, n, endpoint=False) for a, b, n in zip(breaks[:-1], breaks[1:], per)]
                       + [stops[-1:]])
    interval = np.searchsorted(stops, s[:-1], side="right") - 1
    n_seg = np.bincount(interval, minlength=stops.size - 1)
    return s, interval, n_seg
