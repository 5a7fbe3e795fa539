"""One case, as a worker runs it: rebuild (or reuse) the route's grid and solver, move the
solver to the case's vehicle, solve, and return the row. A failure of the case is its row;
:func:`run_case` never raises for it.

Warm starts: a worker keeps the optimum speed of the last cases it finished on each route,
and a case starts its SCP from the one nearest in the swept parameters (relative
differences; once the worker has seen how far the optimum moves per relative change of each
parameter, from the first SCP deltas of its warm-started cases that changed that parameter
alone, each parameter's difference is weighed by it: a battery size whose window does not
bind leaves the optimum where it was, a generator power moves it). The first solve from a
neighbour already uses the final interior-point tolerances, so a case whose optimum is its
neighbour's meets eq. (25) after one solve. Where the worker has also finished a case on
the same line through the parameters (all but the one that differs equal), the start is the
optimum extrapolated linearly from the two: the optimum moves smoothly with a size, and the
first solve lands several times closer (often a solve fewer). Better still, where three
finished cases make a parallelogram with the new one (one step along each of two parameters,
and both), the start is ``a + b - c`` (exact where the two parameters' effects add; measured
4x closer than the line, ``order.py``): eq. (25) then mostly holds after two solves. The
optima a case starts from come with its task (``Task.starts``, chosen by the sweep's
``Planner``, whichever worker found them) or from the worker's own finished cases. A
profile the new vehicle cannot follow costs nothing: if the first convex problem is
infeasible at that reference, the SCP restarts from the automatic one
(:meth:`ScpSolver.run`). The optimum is the same to the SCP's tolerance, in fewer iterations."""

from __future__ import annotations

import itertools
import math
import threading
import time
from collections import OrderedDict, deque
from contextlib import nullcontext

import numpy as np

from ...model import InputError, Vehicle

from ...core.conic import keeping_solvers
from ...core.optima import EXTRAPOLATE_MAX  # a warm start extrapolates at most this many of its two cases' step
from ...core.result import Result
from ...core.scp import DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS, RESTART_NOTE, ScpSolver
from ...core.start import Start
from ...errors import InfeasibleError, PatternError, SolverError
from .cases import (
    OPTIMUM, WORKER_FAILED, RouteSpec, Task, blank_row, case_vehicle, distance as _distance, failed_row, prepare,
    relative as _relative,
)

_ROUTES_PER_WORKER = 2  # assembled problems a worker thread keeps (least recently used dropped)
_OPTIMA_PER_ROUTE = 16  # warm starts a route keeps: enough for a neighbour, bounded on fine grids
# the exact re-drive's Clarabel solver is kept between cases up to this many nodes (its set-up
# is about a quarter of a re-drive; above, the memory of a second KKT system counts more)
_KEEP_REDRIVE_MAX_NODES = 20_000


class _Entry:
    """A route prepared in this worker thread: its grid, initial reference, last solver, the
    optimum speeds of the last cases finished on it with their parameters, per parameter
    the observed first SCP delta per relative change of it (m/s), and the solver of the
    exact re-drive (the fixed-speed problem has one pattern per grid)."""

    __slots__ = ("grid", "v_ref", "solver", "optima", "moves", "kept", "plan")

    def __init__(self, grid, v_ref):
        self.grid, self.v_ref, self.solver = grid, v_ref, None
        self.plan = None  # a route with signals: the last working choice of windows (apps/signals/cases.py)
        self.kept: dict = {}  # the exact re-drive's Clarabel solver (conic.keeping_solvers)
        self.optima: deque[tuple[dict, np.ndarray]] = deque(maxlen=_OPTIMA_PER_ROUTE)
        self.moves: dict[str, deque[float]] = {}

    def weights(self) -> dict[str, float] | None:
        """Weight of each parameter's relative difference: the median observed move of the
        optimum per unit of it; a parameter never seen alone weighs as the heaviest seen
        (None: nothing seen yet, all weigh alike)."""
        seen = {k: float(np.median(m)) for k, m in self.moves.items() if m}
        heaviest = max(seen.values(), default=0.0)
        if not heaviest > 0:
            return None
        # a parameter that never moved the optimum still breaks ties between equal others
        return _Weights({k: max(w, 1e-3 * heaviest) for k, w in seen.items()}, heaviest)

    def observe(self, start: dict, params: dict, delta_mps: float) -> None:
        """A warm start from ``start`` moved the first SCP delta by ``delta_mps``: recorded
        when exactly one parameter differs."""
        if start.keys() != params.keys() or not math.isfinite(delta_mps):
            return
        diff = {k: _relative(start[k], params[k]) for k in params if not isinstance(params[k], str)}
        moved = [k for k, d in diff.items() if d > 0]
        if len(moved) == 1:
            k = moved[0]
            self.moves.setdefault(k, deque(maxlen=_OPTIMA_PER_ROUTE)).append(delta_mps / diff[k])


class _Weights(dict):
    """Observed weights; a parameter without observations weighs ``default``."""

    def __init__(self, seen: dict, default: float):
        super().__init__(seen)
        self.default = default

    def __missing__(self, key):
        return self.default


_local = threading.local()  # one cache per thread: a Dask worker may run cases in several


def clear_cache() -> None:
    """Forget this thread's routes, solvers and warm starts (a benchmark's fresh start)."""
    _local.__dict__.clear()


def _entry(task: Task) -> _Entry:
    return _route_entry(task.route, task.ds)


def _route_entry(route: RouteSpec, ds: float) -> _Entry:
    cache = getattr(_local, "routes", None)
    if cache is None:
        cache = _local.routes = OrderedDict()
    key = (route.label, route.kind, route.key, ds, route.chargers)
    entry = cache.get(key)
    if entry is None:
        entry = _Entry(*prepare(route, ds))
        cache[key] = entry
    cache.move_to_end(key)
    while len(cache) > _ROUTES_PER_WORKER:
        cache.popitem(last=False)
    return entry


def _nearest(entry: _Entry, params: dict) -> tuple[dict, np.ndarray] | None:
    """The finished case nearest to ``params`` on this route (parameters, optimum speed), if any."""
    weights = entry.weights()
    best = min(entry.optima, key=lambda item: _distance(item[0], params, weights), default=None)
    return None if best is None or _distance(best[0], params) == math.inf else best


def _extrapolated(entry: _Entry, near: tuple[dict, np.ndarray], params: dict) -> np.ndarray | None:
    """The optimum speed at ``params`` extrapolated (or interpolated) linearly from the nearest
    finished case and another on the same line through the parameters (they differ from it
    in the one parameter ``params`` differs in), at most ``EXTRAPOLATE_MAX`` of their step
    away; None when the worker has no such pair. Along a grid line the optimum moves
    smoothly with a size: the first solve then lands several times closer than from the
    neighbour alone, and eq. (25) often holds a solve earlier. Clipped to the grid's limits."""
    p0, v0 = near
    moved = [k for k in params if params[k] != p0.get(k)]
    if p0.keys() != params.keys() or len(moved) != 1 or isinstance(params[moved[0]], str):
        return None
    k = moved[0]
    for p1, v1 in reversed(entry.optima):  # the latest first
        if p1.keys() != params.keys() or p1[k] == p0[k] or any(p1[j] != p0[j] for j in params if j != k):
            continue
        t = (params[k] - p0[k]) / (p0[k] - p1[k])
        if abs(t) <= EXTRAPOLATE_MAX:
            return _clipped(entry, v0 + t * (v0 - v1))
    return None


def _clipped(entry: _Entry, v: np.ndarray) -> np.ndarray:
    return np.clip(v, entry.grid.v_min_mps, entry.grid.v_max_mps)


def _parallelogram(entry: _Entry, params: dict) -> np.ndarray | None:
    """``v(a) + v(b) - v(c)`` of three finished cases: ``a`` differs from ``params`` in one
    numeric parameter, ``b`` in another, ``c`` in both (as ``a`` in the one and ``b`` in the
    other); exact where the two parameters move the optimum independently. The nearest such
    three (sum of the two relative differences); None where the worker has none. Clipped to
    the grid's limits."""
    by = {_frozen(p): v for p, v in entry.optima if p.keys() == params.keys()}
    alone: dict[str, list[tuple[dict, np.ndarray]]] = {}  # finished cases that differ in that key alone
    for p, v in entry.optima:
        moved = [k for k in params if p.get(k) != params[k]] if p.keys() == params.keys() else []
        if len(moved) == 1 and not isinstance(params[moved[0]], str):
            alone.setdefault(moved[0], []).append((p, v))
    best = None
    for k, l in itertools.combinations(list(alone), 2):
        for a, va in alone[k]:
            for b, vb in alone[l]:
                vc = by.get(_frozen({**params, k: a[k], l: b[l]}))
                away = _relative(a[k], params[k]) + _relative(b[l], params[l])
                if vc is not None and (best is None or away < best[0]):
                    best = (away, va + vb - vc)
    return None if best is None else _clipped(entry, best[1])


def _frozen(params: dict) -> tuple:
    return tuple(sorted(params.items()))


def _take_starts(entry: _Entry, task: Task) -> None:
    """The optima sent with ``task`` among the worker's own (a case it has is not added twice)."""
    have = {_frozen(p) for p, _ in entry.optima}
    for items, v in task.starts:
        if _frozen(dict(items)) not in have:
            entry.optima.append((dict(items), np.asarray(v, dtype=float)))


def nearest_optimum(entry: _Entry, params: dict) -> np.ndarray | None:
    """The optimum speed of the finished case nearest to ``params`` on this route, if any."""
    best = _nearest(entry, params)
    return None if best is None else best[1]


def _solver(entry: _Entry, vehicle: Vehicle, reuse: bool, v_start: np.ndarray | None = None,
            start: Start | None = None) -> tuple[ScpSolver, bool]:
    """The route's solver moved to ``vehicle`` (``reuse``), else a new one; from ``v_start``,
    or ``start`` (its speeds, and forces that screen a new solver's first solve)."""
    v_ref = entry.v_ref if v_start is None else v_start
    if reuse and entry.solver is not None:
        try:
            entry.solver.set_vehicle(vehicle, v_ref=v_ref)
            return entry.solver, True
        except PatternError:  # the sparsity pattern changed: assemble afresh
            entry.solver = None
    solver = ScpSolver(entry.grid, vehicle, v_ref=v_ref) if start is None else ScpSolver(entry.grid, vehicle, start=start)
    if reuse:
        entry.solver = solver
    return solver, False


def solve_on_route(route: RouteSpec, ds: float, vehicle: Vehicle, v_start: np.ndarray | None = None, *,
                   eps_mps: float = DEFAULT_EPS_MPS, max_iterations: int = DEFAULT_MAX_ITERATIONS,
                   sensitivities=None) -> Result:
    """Solve ``vehicle`` on ``route`` with this worker thread's solver of that route (moved
    with ``set_vehicle``), from ``v_start`` (m/s per node; e.g. the optimum of a nearby
    size) or else the route's automatic reference (a day's: its trips driven alone,
    ``apps/day.trip_reference``). From a given start the first solve is tight (as a sweep's
    warm-started case): where that start is the optimum, eq. (25) holds after one solve.
    ``sensitivities``: the keys the caller will ask ``result.sensitivities_of`` for, computed
    beside the exact re-drive (``ScpSolver.run``). Raises what the solve raises."""
    entry = _route_entry(route, ds)
    if entry.grid.route.signals is not None:
        from ..signals.cases import solve_signal_case  # a route with signals only

        return solve_signal_case(entry, vehicle, ds, eps_mps=eps_mps, max_iterations=max_iterations)
    start = None
    if v_start is None and route.kind == "day":
        start = _day_reference(route, ds, vehicle, eps_mps, max_iterations)
        v_start = None if start is None else start.v_ref_mps
    try:
        solver, _ = _solver(entry, vehicle, True, v_start, start)
        return solver.run(eps_mps=eps_mps, max_iterations=max_iterations, tight_start=v_start is not None,
                          sensitivities=sensitivities)
    except Exception as exc:
        if not isinstance(exc, InfeasibleError):
            entry.solver = None
        raise


def _day_reference(route: RouteSpec, ds: float, vehicle: Vehicle, eps_mps: float, max_iterations: int):
    """A day's first start: its distinct trips solved alone, joined (None: the automatic reference)."""
    from ..day import trip_reference
    from .cases import load_day_of

    day = load_day_of(route)
    return trip_reference(day, day.joined(), vehicle, ds, eps_mps, max_iterations)[0]


def run_case(task: Task, warm: bool = True) -> dict:
    """Solve one case; never raises for a failure of the case itself (it becomes the row).
    ``warm=False`` starts every case from the automatic reference (benchmarks, checks)."""
    start, cpu = time.perf_counter(), time.process_time()
    row = blank_row(task)
    entry = None
    try:
        params = dict(task.params)
        vehicle = case_vehicle(task.vehicle, params)
        row["powertrain"] = vehicle.powertrain
        if task.route.kind == "day":
            return _day_row(task, row, vehicle, params, cpu)
        entry = _entry(task)
        if entry.grid.route.signals is not None:  # each case chooses its windows (or reuses its neighbour's)
            from ..signals.cases import solve_signal_case

            return _solved_row(row, solve_signal_case(entry, vehicle, task.ds, eps_mps=task.eps_mps,
                                                      max_iterations=task.max_iterations), cpu, vehicle, task.prices)
        if warm:
            _take_starts(entry, task)
        near = _nearest(entry, params) if warm else None
        ahead = None if near is None else _parallelogram(entry, params)
        if near is not None and ahead is None:
            ahead = _extrapolated(entry, near, params)
        v_start = None if near is None else near[1] if ahead is None else ahead
        solver, reused = _solver(entry, vehicle, task.reuse, v_start)
        row["reused"] = reused
        row["warm_start"] = v_start is not None  # not a CSV column: seen by on_row and tests
        row["assembly_time_s"] = solver.assembly_time_s
        # from a neighbour's optimum the first solve is tight: where the neighbour's optimum is
        # this case's too (e.g. a battery size whose window does not bind), eq. (25) holds after it
        keep = keeping_solvers(entry.kept) if entry.grid.n_nodes <= _KEEP_REDRIVE_MAX_NODES else nullcontext()
        with keep:
            result = solver.run(eps_mps=task.eps_mps, max_iterations=task.max_iterations,
                                tight_start=v_start is not None)
        if result.ok:
            entry.optima.append((params, result.speed_mps.copy()))
            row[OPTIMUM] = entry.optima[-1][1]  # for the sweep's Planner (order.py); taken off the row there
        if near is not None and ahead is None and result.history and RESTART_NOTE not in result.notes:
            entry.observe(near[0], params, result.history[0].delta_mps)
        return _solved_row(row, result, cpu, vehicle, task.prices)
    except Exception as exc:  # noqa: BLE001 - a failed case is a row, never the end of the sweep
        if entry is not None and not isinstance(exc, InfeasibleError):
            entry.solver = None  # do not reuse a solver that just failed in an unexpected way
        status = ("infeasible" if isinstance(exc, InfeasibleError) else "invalid" if isinstance(exc, InputError)
                  else "solver error" if isinstance(exc, SolverError) else "error")
        row.update(status=status, converged=False, verified=False, solve_time_s=time.perf_counter() - start,
                   cpu_time_s=time.process_time() - cpu, error=f"{type(exc).__name__}: {exc}")
        return row


def _solved_row(row: dict, result, cpu: float, vehicle: Vehicle, prices) -> dict:
    """``row`` with a solved case's figures (the optimum only) and its energy cost."""
    row.update(status=result.status, converged=bool(result.converged), verified=bool(result.verified),
               iterations=result.iterations, solve_time_s=result.solve_time_s)
    _energy(row, result.summary(reference=False), vehicle, prices)
    if not result.ok:
        row["error"] = "; ".join([f"result {result.status}"] + list(result.notes))
    row["cpu_time_s"] = time.process_time() - cpu
    return row


# a solve's figures (Result.summary, DayResult.summary) a row takes where they exist
_ENERGY = ("distance_m", "fuel_mj", "fuel_l_per_100km", "hydrogen_kg", "battery_energy_used_kwh", "electricity_kwh",
           "grid_energy_kwh", "battery_energy_lowest_kwh", "energy_kwh_per_km", "driving_time_s")


def _energy(row: dict, figures: dict, vehicle: Vehicle, prices) -> None:
    """The energy columns of a row from a solve's figures, and its energy cost at ``prices``."""
    row.update({k: figures[k] for k in _ENERGY if figures.get(k) is not None})
    if prices is not None and row.get("distance_m"):
        from ..sizing.costs import energy_cost_eur

        row["energy_cost_eur_per_100km"] = energy_cost_eur(figures, vehicle, prices) * 1e5 / row["distance_m"]


def _day_row(task: Task, row: dict, vehicle: Vehicle, params: dict, cpu: float) -> dict:
    """A day's case: the day solved as one route (``apps/day.py``), every charger at the
    case's ``charger_kw`` (else its own), with its smallest common power when asked. A day
    keeps no solver between cases: its first reference is its trips driven alone."""
    from ..day import solve_day
    from .cases import CHARGER_KW, load_day_of

    day = load_day_of(task.route)
    out = solve_day(day, vehicle, task.ds, charger_kw=params.get(CHARGER_KW), eps_mps=task.eps_mps,
                    max_iterations=task.max_iterations)
    s = out.summary(sensitivities=False)  # a row has no column for them
    s["distance_m"] = s["distance_km"] * 1e3
    s["energy_kwh_per_km"] = s["battery_energy_used_kwh"] / s["distance_km"]
    figures = {**out.result.summary(reference=False, sensitivities=False), **s}
    row.update(status=out.result.status, converged=bool(out.result.converged), verified=bool(out.result.verified),
               iterations=out.result.iterations, solve_time_s=out.solve_time_s, reused=False)
    _energy(row, figures, vehicle, task.prices)
    if not out.ok:
        row["error"] = "; ".join([f"result {out.result.status}"] + list(out.result.notes))
    if task.min_charger and out.ok:
        try:
            smallest = solve_day(day, vehicle, task.ds, min_charger=True, eps_mps=task.eps_mps,
                                 max_iterations=task.max_iterations)
            row["min_charger_kw"] = None if smallest.min_charger_w is None else smallest.min_charger_w / 1e3
        except (InfeasibleError, InputError, SolverError) as exc:
            row["error"] = f"smallest charger: {type(exc).__name__}: {exc}"
    row["cpu_time_s"] = time.process_time() - cpu
    return row


__all__ = ["WORKER_FAILED", "clear_cache", "failed_row", "nearest_optimum", "run_case", "solve_on_route"]
