"""Filter recorded cycles: one or several runs in, a drivable cycle out, checked twice
(exact model on the distance grid, backward simulation in the time domain)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..model import (
    Cycle, CycleOptions, CycleRoute, InputError, Vehicle, cycle_from_arrays, cycles_to_route, load_vehicle, make_grid,
    Signals, read_signals, read_stops, resolve_cycle, unknown_key_error, vehicle_from_mapping,
)

from .backward import BackwardReport, backward_simulate
from ..errors import ScheduleError
from ..core.api import solve_grid
from ..core.reference import check_schedule
from ..core.result import Result, node_times_s, schedule_dwell_s, time_cycle
from ..core.scp import DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS
from ..defaults import DEFAULT_DS_M
from .signals.recorded import recorded_plans
from .signals.search import solve_with_signals

# --stretch relaxes an infeasible budget to the minimum achievable time plus this share,
# so the relaxed interval is not driven at the traction limit all the way.
STRETCH_SLACK = 0.01


@dataclass
class FilterResult:
    result: Result
    cycle_route: CycleRoute = field(repr=False)
    filtered: Cycle = field(repr=False)  # the filtered cycle at 1 Hz
    original_reports: list[BackwardReport] = field(repr=False)
    filtered_report: BackwardReport = field(repr=False)
    relaxations: list[dict]  # budgets relaxed by --stretch

    def filtered_arrivals_s(self) -> np.ndarray:
        """Arrival time at each stop in the filtered cycle (timetable kept: waits included)."""
        g, v = self.result.grid, self.result.speed_mps
        own = ~g.route.signal_stop  # a halt at a red signal is no stop of the line
        return node_times_s(g, v, schedule_dwell_s(g, v))[g.stop_nodes[own]]

    def filtered_departures_s(self) -> np.ndarray:
        """Departure time from each stop in the filtered cycle: after its dwell and the wait
        that keeps the timetable (the last stop: when the cycle ends)."""
        g, v = self.result.grid, self.result.speed_mps
        own = ~g.route.signal_stop
        dwell = schedule_dwell_s(g, v)
        return (node_times_s(g, v, dwell)[g.stop_nodes] + dwell)[own]

    def summary(self) -> dict:
        s = self.result.summary()
        rs = self.cycle_route.run_stops
        s.update(
            cycles=[c.name for c in self.cycle_route.cycles],
            original_unfollowable_samples=int(sum(r.count for r in self.original_reports)),
            filtered_unfollowable_samples=self.filtered_report.count,
            original_backward=[r.summary() for r in self.original_reports],
            filtered_backward=self.filtered_report.summary(),
            original_stop_arrival_times_s=np.mean([r.arrival_s - r.arrival_s[0] for r in rs], axis=0).tolist(),
            filtered_stop_arrival_times_s=self.filtered_arrivals_s().tolist(),
            original_duration_s=float(np.mean([c.duration_s for c in self.cycle_route.cycles])),
            filtered_duration_s=self.filtered.duration_s,
            budgets_s=self.result.grid.budget_s.tolist(),
            relaxations=self.relaxations,
        )
        return s


def _stretch(route, ds: float, vehicle):
    """The route with every budget the vehicle cannot meet relaxed to its minimum time plus
    ``STRETCH_SLACK`` (the route is what the result is verified against), and the list."""
    try:
        check_schedule(make_grid(route, ds), vehicle)
        return route, []
    except ScheduleError as exc:
        relaxed, budget = [], route.budget_s.copy()
        for d in exc.intervals:
            if not np.isfinite(d["min_time_s"]):
                raise
            new = d["min_time_s"] * (1 + STRETCH_SLACK)
            budget[d["interval"]] = new
            relaxed.append({**d, "relaxed_budget_s": new})
        return route.with_budgets(budget), relaxed


def filter_cycles(cycles: list[Cycle], vehicle: Vehicle | None = None, ds: float = DEFAULT_DS_M, *,
                  stop_positions_m=None, stop_dwell_s=None, options: CycleOptions | None = None,
                  signals: Signals | None = None, stretch: bool = False, eps_mps: float = DEFAULT_EPS_MPS,
                  max_iterations: int = DEFAULT_MAX_ITERATIONS, progress=None, summary_ahead: bool = False) -> FilterResult:
    """Filter one or several recorded runs of a line for ``vehicle`` (default bus).

    The route comes from :func:`model.cycles_to_route`; the initial reference is the runs'
    mean speed over distance, so the table's reference column is the recorded driving.
    With ``stretch``, budgets below the minimum achievable time are relaxed to it (plus
    ``STRETCH_SLACK``) and reported; otherwise :class:`ScheduleError` names them. With
    ``signals`` (:class:`model.Signals`, on the runs' clock), each is passed on green or
    halted at until green (``apps/signals/``; the windows the runs used are tried too; the timetable is then the runs' own).
    ``progress(stage, iteration)`` is called after every SCP iteration (:meth:`ScpSolver.run`).
    ``summary_ahead`` (``socp filter``, which prints the whole summary): the recorded driving's
    exact drive and the sensitivities on threads beside the solve (``solve_route``'s option).
    """
    vehicle = vehicle or Vehicle()
    cr = cycles_to_route(cycles, stop_positions_m, stop_dwell_s, options, signals=signals)
    relaxations = []
    if stretch:
        route, relaxations = _stretch(cr.route, ds, vehicle)
        cr = dataclasses.replace(cr, route=route)
    def solve(route, v_ref=None, ahead=False):
        # from a coarser level's optimum on a fine grid (as socp.solve), else from the recording
        grid = make_grid(route, ds)
        recorded = cr.reference_on(grid)
        return solve_grid(vehicle, grid, v_ref=v_ref, start_ref=recorded, table_reference=recorded,
                          eps_mps=eps_mps, max_iterations=max_iterations, progress=progress, summary_ahead=ahead)

    if cr.route.signals is not None:  # not ahead: the search solves many candidate plans
        result = solve_with_signals(cr.route, vehicle, ds, solve, progress=progress,
                                    hints=recorded_plans(cr, cr_options(options).standstill_kmh))
    else:
        result = solve(cr.route, ahead=summary_ahead)
    grid = result.grid
    t, v = time_cycle(grid, result.speed_mps, keep_schedule=True)
    filtered = cycle_from_arrays(t, np.round(v * 3.6, 4), name="filtered")  # as written to disk
    return FilterResult(
        result=result, cycle_route=cr, filtered=filtered,
        original_reports=[backward_simulate(c, vehicle, grade_percent=_step_grade(c, cr_options(options)))
                          for c in cycles],
        filtered_report=backward_simulate(filtered, vehicle, route=cr.route), relaxations=relaxations,
    )


def cr_options(options: CycleOptions | None) -> CycleOptions:
    return options or CycleOptions()


def _step_grade(cycle: Cycle, options: CycleOptions) -> np.ndarray | None:
    """The grade of each step of a recorded cycle (the mean of its two samples), or None."""
    g = cycle.grade_over_distance(options.grade_window_m)
    return None if g is None else 0.5 * (g[:-1] + g[1:])


def _as_vehicle(vehicle) -> Vehicle:
    if vehicle is None or isinstance(vehicle, Vehicle):
        return vehicle or Vehicle()
    if isinstance(vehicle, Mapping):
        return vehicle_from_mapping(dict(vehicle), where="filter_cycle vehicle")
    if isinstance(vehicle, (str, Path)):
        return load_vehicle(vehicle)
    raise InputError(f"filter_cycle: vehicle must be a Vehicle, a mapping of vehicle-file keys or a TOML path, "
                     f"got {vehicle!r}")


def filter_cycle(cycle, vehicle=None, ds: float = DEFAULT_DS_M, *, stops=None, signals=None, stretch: bool = False,
                 eps_mps: float = DEFAULT_EPS_MPS, max_iterations: int = DEFAULT_MAX_ITERATIONS, progress=None,
                 **options) -> FilterResult:
    """One call, as ``socp filter`` does it: ``socp.filter_cycle("braunschweig")``.

    ``cycle``: a bundled cycle name, a CSV path or a :class:`Cycle`, or a list of them (runs
    of one line). ``vehicle``: a :class:`Vehicle`, a mapping of vehicle-file keys in their
    units (``{"egu_power_max_kw": 150}``) or a vehicle TOML path; default the bus.
    ``stops``: a ``stop_position_m,dwell_s`` CSV path or ``(positions_m, dwell_s)``.
    ``signals``: a ``signal_position_m,t_first_green_s,green_s,red_s`` CSV path or a
    :class:`model.Signals`.
    ``options``: fields of :class:`CycleOptions` (``speed_margin_kmh=3``, ``time_margin=0``,
    ...). Returns the :class:`FilterResult` (``.result``, ``.filtered``, ``.summary()``).
    """
    runs = list(cycle) if isinstance(cycle, (list, tuple)) else [cycle]
    cycles = [c if isinstance(c, Cycle) else resolve_cycle(c) for c in runs]
    known = [f.name for f in dataclasses.fields(CycleOptions)]
    for key in options:
        if key not in known:
            raise unknown_key_error(key, known, "filter_cycle")
    positions = dwell = None
    if isinstance(stops, (str, Path)):
        positions, dwell = read_stops(stops)
    elif stops is not None:
        positions, dwell = stops
    if isinstance(signals, (str, Path)):
        signals = read_signals(signals)
    return filter_cycles(cycles, _as_vehicle(vehicle), ds, stop_positions_m=positions, stop_dwell_s=dwell, signals=signals,
                         options=CycleOptions(**options), stretch=stretch, eps_mps=eps_mps,
                         max_iterations=max_iterations, progress=progress)


__all__ = ["FilterResult", "STRETCH_SLACK", "filter_cycle", "filter_cycles"]
