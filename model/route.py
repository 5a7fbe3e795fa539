"""A route in the distance domain (docs/method.md, section 1) and its TOML file format.

Distances in metres, speeds in m/s inside (km/h in files), grades in percent, times in s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .toml_keys import check_keys, read_toml
from .errors import InputError
from .units import KMH
from .resources import line_path
from .signals import Signals, signals_from_tables
from .chargers import Chargers


def _array(values, name: str, where: str, allow_inf: bool = False, allow_nan: bool = False) -> np.ndarray:
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{where}: {name} must be a list of numbers, got {values!r}") from None
    if arr.ndim != 1:
        raise InputError(f"{where}: {name} must be a one-dimensional list")
    bad = np.flatnonzero(~(np.isfinite(arr) | (allow_inf & (arr == np.inf)) | (allow_nan & np.isnan(arr))))
    if bad.size:
        raise InputError(f"{where}: {name}[{bad[0]}] is {arr[bad[0]]!r}; expected a finite number")
    return arr


def _increasing(arr: np.ndarray, name: str, where: str, strict: bool = True) -> None:
    step = np.diff(arr)
    bad = np.flatnonzero(step <= 0 if strict else step < 0)
    if bad.size:
        i = bad[0] + 1
        raise InputError(f"{where}: {name} must increase; entry {i} is {arr[i]:g} after {arr[i - 1]:g}")


# Bounds on what makes physical sense for a bus route; beyond them an input is a typo, and
# accepting it costs minutes and gigabytes (the 1 Hz cycle has a row per second of dwell).
MAX_TIME_S = 86400.0  # a dwell or an interval budget longer than a day
MAX_LENGTH_M = 1.0e6  # a route longer than 1000 km


def _dwell_before(dwell: np.ndarray) -> np.ndarray:
    """Per stop, the dwells of the stops strictly between the first and it."""
    cum = np.concatenate([[0.0], np.cumsum(dwell[1:])])  # through stop k: the dwells of stops 1..k
    return np.concatenate([[0.0], cum[:-1]])[: dwell.size]


def interval_name(j: int, stop_positions_m) -> str:
    """Interval ``j`` (0-based) as people count it: 1-based, with the stops it joins."""
    return f"interval {int(j) + 1} ({stop_positions_m[j]:g} m -> {stop_positions_m[j + 1]:g} m)"


@dataclass(frozen=True, eq=False)
class Route:
    """Stops, speed limits, grade and the time budget of each interval between stops.

    ``speed_limit_mps[i]`` holds from ``speed_limit_positions_m[i]`` to the next position
    (the last one to the end); the same for ``speed_min_mps``. The grade is linear between
    its points and constant beyond them. ``budget_s[j]`` is the driving-time budget of
    interval j, from stop j to stop j+1 (dwell not included); ``inf`` where the interval has
    none, which an ``arrive_by_s`` of a later stop must then bound.

    ``arrive_by_s[k]`` (NaN: none): the bus arrives at stop k no later than this many seconds
    after it leaves the first stop, counting the driving time of every interval before and
    the dwells of the stops between (a timetable's time at that stop, e.g. from GTFS).
    """

    stop_positions_m: np.ndarray
    budget_s: np.ndarray
    speed_limit_positions_m: np.ndarray
    speed_limit_mps: np.ndarray
    dwell_s: np.ndarray | None = None
    speed_min_positions_m: np.ndarray | None = None
    speed_min_mps: np.ndarray | None = None
    grade_positions_m: np.ndarray | None = None
    grade_percent: np.ndarray | None = None
    payload_kg: np.ndarray | None = None  # on board over each interval (passengers), default 0
    signals: Signals | None = None  # traffic signals (model/signals.py)
    # a choice of green window per signal (``SignalPlan``), made by the solver
    # (socp/core/signals.py); a signal planned as a halt is a stop of this route, flagged in
    # ``signal_stop``, whose budgets split at the green start it leaves at
    signal_plan: "SignalPlan | None" = None
    signal_stop: np.ndarray | None = None
    chargers: Chargers | None = None  # chargers at stops (model/chargers.py): ``charger_kw`` of [[stops]]
    # the bus keeps a timetable (a recorded trip's, or a route with signals): time an interval
    # leaves unused of its budget is spent standing at the stop it ends at, auxiliaries on
    timetable: bool = False
    arrive_by_s: np.ndarray | None = None  # (n_stops,) latest arrival after leaving the first stop, NaN: none
    name: str = "route"
    source: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        w = f"route '{self.name}'"
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 - frozen dataclass
        stops = _array(self.stop_positions_m, "stop positions", w)
        if stops.size < 2:
            raise InputError(f"{w}: needs at least two stops, got {stops.size}")
        _increasing(stops, "stop positions", w)
        set_("stop_positions_m", stops)
        budget = _array(self.budget_s, "time budgets", w, allow_inf=True)
        if budget.size != stops.size - 1:
            raise InputError(f"{w}: {stops.size} stops need {stops.size - 1} interval budgets, got {budget.size}")
        bad = np.flatnonzero(budget <= 0)
        if bad.size:
            raise InputError(f"{w}: budget of {interval_name(bad[0], stops)} must be > 0 s, got {budget[bad[0]]:g}")
        bad = np.flatnonzero((budget > MAX_TIME_S) & np.isfinite(budget))
        if bad.size:
            raise InputError(f"{w}: budget of {interval_name(bad[0], stops)} is {budget[bad[0]]:g} s; at most {MAX_TIME_S:g} s "
                             f"(a day) makes sense for one interval of a bus route")
        if stops[-1] - stops[0] > MAX_LENGTH_M:
            raise InputError(f"{w}: length {stops[-1] - stops[0]:g} m; at most {MAX_LENGTH_M:g} m (1000 km) makes sense "
                             f"for one route")
        set_("budget_s", budget)
        dwell = np.zeros(stops.size) if self.dwell_s is None else _array(self.dwell_s, "dwell times", w)
        if dwell.size != stops.size:
            raise InputError(f"{w}: {stops.size} stops need {stops.size} dwell times, got {dwell.size}")
        if np.any(dwell < 0):
            raise InputError(f"{w}: dwell of stop {np.flatnonzero(dwell < 0)[0]} must be >= 0 s")
        bad = np.flatnonzero(dwell > MAX_TIME_S)
        if bad.size:
            raise InputError(f"{w}: dwell of stop {bad[0]} is {dwell[bad[0]]:g} s; at most {MAX_TIME_S:g} s (a day) "
                             f"makes sense at a bus stop")
        set_("dwell_s", dwell)
        self._check_arrive_by(w, stops, budget, dwell)
        payload = np.zeros(stops.size - 1) if self.payload_kg is None else _array(self.payload_kg, "payload", w)
        if payload.size != stops.size - 1:
            raise InputError(f"{w}: {stops.size - 1} intervals need {stops.size - 1} payloads, got {payload.size}")
        if np.any(payload < 0):
            j = int(np.flatnonzero(payload < 0)[0])
            raise InputError(f"{w}: load_kg of stop {j + 1} (payload over {interval_name(j, stops)}) must be >= 0 kg, "
                             f"got {payload[j]:g}")
        set_("payload_kg", payload)
        for kind in ("speed_limit", "speed_min"):
            pos_name = f"{kind}_positions_m"
            val_name = "speed_limit_mps" if kind == "speed_limit" else "speed_min_mps"
            pos, val = getattr(self, pos_name), getattr(self, val_name)
            if pos is None and val is None:
                continue
            if pos is None or val is None:
                raise InputError(f"{w}: {kind} needs both positions and values")
            pos, val = _array(pos, f"{kind} positions", w), _array(val, f"{kind} values", w)
            if pos.size == 0 or pos.size != val.size:
                raise InputError(f"{w}: {kind} needs as many positions as values, got {pos.size} and {val.size}")
            _increasing(pos, f"{kind} positions", w)
            if pos[0] > stops[0]:
                raise InputError(f"{w}: {kind} starts at {pos[0]:g} m, after the first stop at {stops[0]:g} m")
            if kind == "speed_limit" and np.any(val <= 0):
                i = np.flatnonzero(val <= 0)[0]
                raise InputError(f"{w}: speed limit {i} must be > 0 km/h, got {val[i] / KMH:g}")
            if kind == "speed_min" and np.any(val < 0):
                raise InputError(f"{w}: minimum speeds must be >= 0")
            set_(pos_name, pos)
            set_(val_name, val)
        if (self.grade_positions_m is None) != (self.grade_percent is None):
            raise InputError(f"{w}: grade needs both positions and percent")
        if self.grade_positions_m is not None:
            gp = _array(self.grade_positions_m, "grade positions", w)
            gv = _array(self.grade_percent, "grade percent", w)
            if gp.size == 0 or gp.size != gv.size:
                raise InputError(f"{w}: grade needs as many positions as values, got {gp.size} and {gv.size}")
            _increasing(gp, "grade positions", w)
            if np.any(np.abs(gv) > 40):
                raise InputError(f"{w}: grade must be within +-40 %, got {gv[np.argmax(np.abs(gv))]:g}")
            set_("grade_positions_m", gp)
            set_("grade_percent", gv)
        flag = np.zeros(stops.size, dtype=bool) if self.signal_stop is None else np.asarray(self.signal_stop, bool)
        set_("signal_stop", flag)
        if self.signals is not None:
            sig = self.signals
            for i in range(sig.n):
                p = sig.position_m[i]
                at = np.flatnonzero(np.isclose(stops, p, rtol=0, atol=1e-9))
                if p <= stops[0] or p >= stops[-1]:
                    raise InputError(f"{sig.source}: {sig.rows[i]}: the signal at {p:g} m lies outside {w}, which runs "
                                     f"from {stops[0]:g} m to {stops[-1]:g} m")
                if at.size and not flag[at[0]]:
                    raise InputError(f"{sig.source}: {sig.rows[i]}: the signal at {p:g} m stands at a stop of {w}; "
                                     f"a bus leaving a stop passes no signal there (move it or leave it out)")
        if self.chargers is not None:
            self.chargers.check_on(stops, w)

    def charger_w(self) -> np.ndarray:
        """Grid-side power (W) of the charger at each stop (0: none; ``model/chargers.py``)."""
        if self.chargers is None:
            return np.zeros(self.stop_positions_m.size)
        return self.chargers.at_stops(self.stop_positions_m)

    def _check_arrive_by(self, w: str, stops: np.ndarray, budget: np.ndarray, dwell: np.ndarray) -> None:
        """``arrive_by_s`` as the rows need it, and every interval's time bounded: by its
        budget or by an arrive-by of a stop after it (else nothing would bound how slowly
        the bus may drive there, and the problem would have no finite time horizon)."""
        if self.arrive_by_s is None:
            by = np.full(stops.size, np.nan)
        else:
            by = _array(self.arrive_by_s, "arrive_by_s", w, allow_nan=True)
            if by.size != stops.size:
                raise InputError(f"{w}: {stops.size} stops need {stops.size} arrive_by_s values (NaN: none), got {by.size}")
        given = np.flatnonzero(np.isfinite(by))
        if given.size and given[0] == 0:
            raise InputError(f"{w}: arrive_by_s on the first stop: the time is counted from leaving it; remove it")
        bad = given[(by[given] <= 0) | (by[given] > MAX_TIME_S)]
        if bad.size:
            raise InputError(f"{w}: arrive_by_s of stop {bad[0]} ({stops[bad[0]]:g} m) must be > 0 s and at most "
                             f"{MAX_TIME_S:g} s (a day), got {by[bad[0]]:g}")
        drive = by - _dwell_before(dwell)
        bad = given[drive[given] <= 0]
        if bad.size:
            k = bad[0]
            raise InputError(f"{w}: arrive_by_s of stop {k} ({stops[k]:g} m) is {by[k]:g} s, but the dwells of the stops "
                             f"before it take {by[k] - drive[k]:g} s: no time is left to drive there")
        if self.signals is not None and given.size:
            raise InputError(f"{w}: arrive_by_s and [[signals]] together are not supported (a signal's green windows "
                             f"are timed from the interval budgets)")
        if self.timetable and not np.all(np.isfinite(budget)):
            raise InputError(f"{w}: a route that keeps a timetable needs a budget on every interval")
        covered = np.zeros(budget.size, dtype=bool)
        if given.size:
            covered[: given[-1]] = True  # interval j ends at stop j+1 <= the last stop with an arrive-by
        bad = np.flatnonzero(~np.isfinite(budget) & ~covered)
        if bad.size:
            raise InputError(f"{w}: {interval_name(bad[0], stops)} has no time budget (max_time_s) and no stop at or after "
                             f"its end has arrive_by_s: nothing would bound the time there; give one of them")
        object.__setattr__(self, "arrive_by_s", None if self.arrive_by_s is None else by)

    def arrive_by_driving_s(self) -> np.ndarray:
        """Per stop, the most driving time from the first stop's departure that its
        ``arrive_by_s`` leaves (the dwells of the stops between taken out); NaN: none."""
        if self.arrive_by_s is None:
            return np.full(self.stop_positions_m.size, np.nan)
        return self.arrive_by_s - _dwell_before(self.dwell_s)

    def budget_bound_s(self) -> np.ndarray:
        """Per interval, its budget, or where it has none the bound the arrive-by times imply
        (the driving time that the first arrive-by at or after its end leaves, all the other
        intervals taken as instant): finite always, for what needs a time per interval (the
        schedule rows, the reference, the DP)."""
        drive = self.arrive_by_driving_s()[1:]
        # min over the stops k >= j+1 of their driving time left (NaN: none -> inf)
        later = np.minimum.accumulate(np.where(np.isfinite(drive), drive, np.inf)[::-1])[::-1]
        return np.minimum(self.budget_s, later)

    @property
    def keeps_timetable(self) -> bool:
        """Whether the bus keeps its timetable (see ``timetable``; always with signals)."""
        return bool(self.timetable or self.signals is not None)

    def timetable_departures_s(self) -> np.ndarray:
        """When the bus leaves each stop on its timetable: the budgets and dwells before
        it and its own dwell (time 0 is the arrival at the first stop)."""
        return np.cumsum(self.dwell_s) + np.concatenate([[0.0], np.cumsum(self.budget_s)])

    def signal_interval(self) -> np.ndarray:
        """The interval each signal lies in (a halted signal: the one it ends)."""
        p = self.signals.position_m
        return np.clip(np.searchsorted(self.stop_positions_m, p, side="left") - 1, 0, self.n_intervals - 1)

    def with_signal_plan(self, plan: "SignalPlan") -> "Route":
        """This route with ``plan``'s halts as stops (each leaves at the start of its green
        window: the interval's budget splits there) and its pass windows recorded. Raises
        InputError when a halt's green start leaves no time on either side of it."""
        import dataclasses

        base = self.without_signal_plan()
        sig = base.signals
        depart = base.timetable_departures_s()
        stops, budget, dwell, load = [], [], [], []
        flag = []
        halts = [i for i in range(sig.n) if plan.halt[i]]
        j_of = base.signal_interval()
        for j in range(base.n_intervals):
            stops.append(base.stop_positions_m[j])
            dwell.append(base.dwell_s[j])
            flag.append(False)
            t = depart[j]
            for i in (h for h in halts if j_of[h] == j):
                a = sig.aimed_window(i, plan.window[i])[0]
                if not t < a < depart[j] + base.budget_s[j]:
                    raise InputError(f"{sig.describe(i)}: a halt there leaving at green start {a:.1f} s leaves no time "
                                     f"in {base.interval_name(j)} (it runs from {depart[j]:.1f} s to "
                                     f"{depart[j] + base.budget_s[j]:.1f} s)")
                budget.append(a - t)
                load.append(base.payload_kg[j])
                stops.append(sig.position_m[i])
                dwell.append(0.0)
                flag.append(True)
                t = a
            budget.append(depart[j] + base.budget_s[j] - t)
            load.append(base.payload_kg[j])
        stops.append(base.stop_positions_m[-1])
        dwell.append(base.dwell_s[-1])
        flag.append(False)
        return dataclasses.replace(base, stop_positions_m=np.array(stops), budget_s=np.array(budget),
                                   dwell_s=np.array(dwell), payload_kg=np.array(load), signal_stop=np.array(flag),
                                   signal_plan=plan)

    def without_signal_plan(self) -> "Route":
        """The route as given: halts taken out again (their budgets joined)."""
        import dataclasses

        if self.signal_plan is None:
            return self
        keep = ~self.signal_stop
        j_of = np.cumsum(keep)[:-1] - 1  # the user's interval of each interval here
        budget = np.bincount(j_of, weights=self.budget_s)
        return dataclasses.replace(self, stop_positions_m=self.stop_positions_m[keep], budget_s=budget,
                                   dwell_s=self.dwell_s[keep], payload_kg=self.payload_kg[keep[:-1]],
                                   signal_stop=None, signal_plan=None)

    def signal_windows_s(self) -> np.ndarray:
        """(n_signals, 2) green window each signal must be passed in under the plan (its
        aimed part, ``Signals.aimed_window``); NaN for halted signals (they leave at their
        green start) and without a plan."""
        out = np.full((0 if self.signals is None else self.signals.n, 2), np.nan)
        if self.signal_plan is not None:
            for i in range(out.shape[0]):
                if not self.signal_plan.halt[i]:
                    out[i] = self.signals.aimed_window(i, self.signal_plan.window[i])
        return out

    @property
    def n_intervals(self) -> int:
        return self.stop_positions_m.size - 1

    @property
    def length_m(self) -> float:
        return float(self.stop_positions_m[-1] - self.stop_positions_m[0])

    def speed_limit_at(self, s: np.ndarray) -> np.ndarray:
        """v_max(s) in m/s (right-continuous piecewise constant)."""
        i = np.searchsorted(self.speed_limit_positions_m, s, side="right") - 1
        return self.speed_limit_mps[np.clip(i, 0, None)]

    def grade_at(self, s: np.ndarray) -> np.ndarray:
        """Grade in percent, linear between points."""
        if self.grade_positions_m is None:
            return np.zeros_like(np.asarray(s, dtype=float))
        return np.interp(s, self.grade_positions_m, self.grade_percent)

    def breakpoints_m(self) -> np.ndarray:
        """Where the grade, the speed limit or the minimum speed changes (kinks and steps)."""
        pts = [self.speed_limit_positions_m[1:]]
        if self.speed_min_positions_m is not None:
            pts.append(self.speed_min_positions_m[1:])
        if self.grade_positions_m is not None:
            pts.append(self.grade_positions_m)
        return np.unique(np.concatenate(pts))

    def grade_over(self, s_nodes: np.ndarray) -> "SegmentGrades":
        """The grade on the segments between ``s_nodes`` (absolute positions, increasing),
        from the route itself: at the nodes, its extremes at the breakpoints strictly inside
        each segment, and the exact segment means of sin(alpha) and cos(alpha)."""
        return segment_grades(self, np.asarray(s_nodes, dtype=float))

    def interval_name(self, j: int) -> str:
        """How messages and tables name interval ``j`` (0-based inside): 1-based, by its
        stops, e.g. ``interval 3 (1290 m -> 2210 m)``."""
        return interval_name(j, self.stop_positions_m)

    def with_budgets(self, budget_s) -> "Route":
        import dataclasses

        return dataclasses.replace(self, budget_s=np.asarray(budget_s, dtype=float))


@dataclass(frozen=True, eq=False)
class SignalPlan:
    """Per signal: the index of the green window it is passed in (or, halted, left at the
    start of), whether the bus halts at it, and whether its earliest-passing row is written
    with tangents (``assemble.scp_problem.signal_rows``; default: on the time variables)."""

    window: tuple
    halt: tuple
    tangent: tuple | None = None

    def __post_init__(self) -> None:
        if self.tangent is None:
            object.__setattr__(self, "tangent", (False,) * len(self.window))

    def describe(self, signals: Signals) -> str:
        return ", ".join(f"{i + 1}:{'halt ' if h else ''}{n}" for i, (n, h) in enumerate(zip(self.window, self.halt)))


@dataclass(frozen=True, eq=False)
class SegmentGrades:
    """The route's grade seen by the segments of a node grid (see :meth:`Route.grade_over`)."""

    node_percent: np.ndarray  # (N+1,) at the nodes
    inner_min_percent: np.ndarray  # (N,) over breakpoints inside a segment (+inf if none)
    inner_max_percent: np.ndarray  # (N,) (-inf if none)
    mean_sin: np.ndarray  # (N,) distance mean of sin(alpha) over the segment
    mean_cos: np.ndarray  # (N,)


def _mean_over_piece(g0: np.ndarray, g1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact means of sin(alpha), cos(alpha) where tan(alpha) = g goes linearly g0 -> g1:
    the integrals of g / sqrt(1 + g^2) and 1 / sqrt(1 + g^2) over g, divided by g1 - g0,
    written without cancellation (equal grades included)."""
    r0, r1 = np.sqrt(1 + g0 * g0), np.sqrt(1 + g1 * g1)
    mean_sin = (g0 + g1) / (r0 + r1)
    dg = g1 - g0
    # asinh(g1) - asinh(g0) = asinh(g1 r0 - g0 r1); below 1e-6 the midpoint value is exact
    # to 1e-12
    num = np.arcsinh(g1 * r0 - g0 * r1)
    mean_cos = np.where(np.abs(dg) > 1e-6, num / np.where(np.abs(dg) > 1e-6, dg, 1.0),
                        1.0 / np.sqrt(1 + (0.5 * (g0 + g1)) ** 2))
    return mean_sin, mean_cos


def segment_grades(route: "Route", s_nodes: np.ndarray) -> SegmentGrades:
    """See :meth:`Route.grade_over`."""
    n_seg = s_nodes.size - 1
    inner = np.array([]) if route.grade_positions_m is None else route.grade_positions_m
    inner = inner[(inner > s_nodes[0]) & (inner < s_nodes[-1])]
    inner = inner[~np.isin(inner, s_nodes)]
    pts = np.union1d(s_nodes, inner)
    g = route.grade_at(pts) / 100.0
    seg_of_piece = np.searchsorted(s_nodes, pts[:-1], side="right") - 1
    length = np.diff(pts)
    ms, mc = _mean_over_piece(g[:-1], g[1:])
    total = np.bincount(seg_of_piece, weights=length, minlength=n_seg)
    empty = total <= 0  # a segment of zero length (e.g. a standstill step of a cycle)
    at = np.arctan(route.grade_at(s_nodes[:-1]) / 100.0)
    safe = np.where(empty, 1.0, total)
    mean_sin = np.where(empty, np.sin(at), np.bincount(seg_of_piece, weights=length * ms, minlength=n_seg) / safe)
    mean_cos = np.where(empty, np.cos(at), np.bincount(seg_of_piece, weights=length * mc, minlength=n_seg) / safe)
    lo, hi = np.full(n_seg, np.inf), np.full(n_seg, -np.inf)
    if inner.size:
        k = np.searchsorted(s_nodes, inner, side="right") - 1
        gi = route.grade_at(inner)
        np.minimum.at(lo, k, gi)
        np.maximum.at(hi, k, gi)
    return SegmentGrades(node_percent=route.grade_at(s_nodes), inner_min_percent=lo, inner_max_percent=hi,
                         mean_sin=mean_sin, mean_cos=mean_cos)


_TOP_KEYS = {"name", "stops", "speed_limit", "speed_min", "grade", "signals", "description"}
_STOP_KEYS = {"position_m", "dwell_s", "max_time_s", "arrive_by_s", "load_kg", "name"}
_TABLE_KEYS = {"speed_limit": {"position_m", "kmh"}, "speed_min": {"position_m", "kmh"}, "grade": {"position_m", "percent"}}
_STOP_KEYS = _STOP_KEYS | {"charger_kw"}  # a charger at the stop (model/chargers.py: _stop_chargers)


def route_from_mapping(data: dict, where: str = "route") -> Route:
    """Build a route from the TOML schema documented in the README."""
    check_keys(data, _TOP_KEYS, where)
    stops = data.get("stops")
    if not isinstance(stops, list) or len(stops) < 2:
        raise InputError(f"{where}: needs at least two [[stops]] tables")
    pos, dwell, budget, load, arrive_by = [], [], [], [], []
    for i, stop in enumerate(stops):
        w = f"{where}: stops[{i}]"
        if not isinstance(stop, dict):
            raise InputError(f"{w}: must be a table")
        check_keys(stop, _STOP_KEYS, w)
        if "position_m" not in stop:
            raise InputError(f"{w}: position_m is missing")
        for key in ("position_m", "dwell_s", "max_time_s", "arrive_by_s", "load_kg"):
            if key in stop and (isinstance(stop[key], bool) or not isinstance(stop[key], (int, float))):
                raise InputError(f"{w}: {key} must be a number, got {stop[key]!r}")
        pos.append(float(stop["position_m"]))
        if i == len(stops) - 1 and stop.get("load_kg", 0.0) != 0:
            raise InputError(f"{w}: load_kg on the last stop has no interval after it (a stop's load is on board "
                             f"from that stop to the next)")
        dwell.append(float(stop.get("dwell_s", 0.0)))
        load.append(float(stop.get("load_kg", 0.0)))
        arrive_by.append(float(stop.get("arrive_by_s", np.nan)))
        if i == 0:
            if "max_time_s" in stop:
                raise InputError(f"{w}: the first stop has no interval ending at it; remove max_time_s")
        else:
            # without a budget, an arrive_by_s here or later bounds the interval (Route checks it)
            if "max_time_s" not in stop and not any("arrive_by_s" in later for later in stops[i:]
                                                    if isinstance(later, dict)):
                raise InputError(f"{w}: max_time_s (budget of the interval ending here) is missing, and no stop "
                                 f"from here on has arrive_by_s to bound it")
            budget.append(float(stop.get("max_time_s", np.inf)))
    if "speed_limit" not in data:
        raise InputError(f"{where}: [speed_limit] table is missing")
    tables = {}
    for name, keys in _TABLE_KEYS.items():
        table = data.get(name)
        if table is None:
            continue
        if not isinstance(table, dict):
            raise InputError(f"{where}: [{name}] must be a table")
        check_keys(table, keys, f"{where}: [{name}]")
        for key in keys:
            if key not in table:
                raise InputError(f"{where}: [{name}] {key} is missing")
            value = table[key]
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                value = [value]
            tables[(name, key)] = _array(value, f"[{name}] {key}", where)
    kmh = lambda name: tables[(name, "kmh")] * KMH if (name, "kmh") in tables else None  # noqa: E731
    return Route(
        name=str(data.get("name", "route")),
        stop_positions_m=np.array(pos),
        dwell_s=np.array(dwell),
        payload_kg=np.array(load[:-1]),
        budget_s=np.array(budget),
        arrive_by_s=np.array(arrive_by) if np.any(np.isfinite(arrive_by)) else None,
        speed_limit_positions_m=tables[("speed_limit", "position_m")],
        speed_limit_mps=kmh("speed_limit"),
        speed_min_positions_m=tables.get(("speed_min", "position_m")),
        speed_min_mps=kmh("speed_min"),
        grade_positions_m=tables.get(("grade", "position_m")),
        grade_percent=tables.get(("grade", "percent")),
        signals=signals_from_tables(data["signals"], where) if "signals" in data else None,
        chargers=_stop_chargers(stops, where),
        source=where,
    )


def _stop_chargers(stops: list, where: str) -> Chargers | None:
    """The chargers of a route file: ``charger_kw`` (grid side, >= 0; 0 or absent: none) on
    its [[stops]] tables (already checked to be tables with a position)."""
    power_kw = []
    for i, stop in enumerate(stops):
        value = stop.get("charger_kw", 0.0)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value < float("inf"):
            raise InputError(f"{where}: stops[{i}]: charger_kw must be a number >= 0 (kW, the charger's grid-side "
                             f"power), got {value!r}")
        power_kw.append(float(value))
    if not any(power_kw):
        return None
    return Chargers(np.array([float(s["position_m"]) for s in stops]), np.array(power_kw) * 1e3)


def load_route(path: str | Path) -> Route:
    """Read a TOML route file (schema in the README)."""
    return route_from_mapping(read_toml(path, "route"), where=str(path))


def builtin_route() -> Route:
    """The built-in 28-stop example bus line (``model/lines/example_line.toml``)."""
    return load_route(line_path("example_line"))
