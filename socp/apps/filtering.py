"""Filter recorded cycles: one or several runs in, a drivable cycle out, checked twice
(exact model on the distance grid, backward simulation in the time domain)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..model import Cycle, CycleOptions, CycleRoute, Vehicle, cycle_from_arrays, cycles_to_route, make_grid

from .backward import BackwardReport, backward_simulate
from ..errors import ScheduleError
from ..core.reference import check_schedule
from ..core.result import Result, node_times_s, schedule_dwell_s, time_cycle
from ..core.scp import DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS, ScpSolver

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
        return node_times_s(g, v, schedule_dwell_s(g, v))[g.stop_nodes]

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


def filter_cycles(cycles: list[Cycle], vehicle: Vehicle | None = None, ds: float = 10.0, *,
                  stop_positions_m=None, stop_dwell_s=None, options: CycleOptions | None = None,
                  stretch: bool = False, eps_mps: float = DEFAULT_EPS_MPS,
                  max_iterations: int = DEFAULT_MAX_ITERATIONS) -> FilterResult:
    """Filter one or several recorded runs of a line for ``vehicle`` (default bus).

    The route comes from :func:`model.cycles_to_route`; the initial reference is the runs'
    mean speed over distance, so the table's reference column is the recorded driving.
    With ``stretch``, budgets below the minimum achievable time are relaxed to it (plus
    ``STRETCH_SLACK``) and reported; otherwise :class:`ScheduleError` names them.
    """
    vehicle = vehicle or Vehicle()
    cr = cycles_to_route(cycles, stop_positions_m, stop_dwell_s, options)
    relaxations = []
    if stretch:
        route, relaxations = _stretch(cr.route, ds, vehicle)
        cr = dataclasses.replace(cr, route=route)
    grid = make_grid(cr.route, ds)
    solver = ScpSolver(grid, vehicle, v_ref=cr.reference_on(grid))
    result = solver.run(eps_mps=eps_mps, max_iterations=max_iterations)
    t, v = time_cycle(grid, result.speed_mps, keep_schedule=True)
    filtered = cycle_from_arrays(t, np.round(v * 3.6, 4), name="filtered")  # as written to disk
    return FilterResult(
        result=result, cycle_route=cr, filtered=filtered,
        original_reports=[backward_simulate(c, vehicle) for c in cycles],
        filtered_report=backward_simulate(filtered, vehicle, route=cr.route), relaxations=relaxations,
    )
