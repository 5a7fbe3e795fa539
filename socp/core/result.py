"""The result of a solve: the filtered profile, its figures, history and verification."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import Grid, Vehicle
from ..model.physics import segment_times_s
from ..model.stops import stop_events
from ..model.units import KWH_J

from .ahead import ReferenceAhead
from .evaluate import Evaluation, evaluate_profile, figures
from .sensitivity import DualPoint, Sensitivities, sensitivities
from .signal_report import SignalReport


@dataclass
class Iteration:
    iteration: int
    delta_mps: float  # eq. (25): sum |v_r - v*| ds / s_f
    objective_mj: float  # fuel of the convex problem (model, at the reference)
    status: str
    ipm_iterations: int
    solve_time_s: float  # Clarabel solve()
    update_time_s: float  # re-linearisation and in-place solver update before this solve
    tolerance: str = "final"  # "loose" (steering: 1e-6; a sizing loop's first solve 1e-5) or "final" (1e-8)
    rows: int = 0  # constraint rows Clarabel saw (screening leaves out limit rows far from binding)
    # how the reference was chosen: "plain" (the last solution), "accelerated" (extrapolated,
    # core/acceleration.py), "plain, extrapolation failed" (its problem failed: solved again)
    step: str = "plain"


@dataclass
class Result:
    """Filtered driving cycle. SI arrays on the node grid; figures in ``summary()``."""

    grid: Grid = field(repr=False)
    vehicle: Vehicle = field(repr=False)
    optimum: Evaluation = field(repr=False)
    reference_v_mps: np.ndarray = field(repr=False)  # the profile of the table's reference column (or a callable: below)
    converged: bool
    history: list[Iteration]
    status: str  # "optimal", "not converged", "not verified"
    assembly_time_s: float
    solve_time_s: float  # wall time of the whole optimisation: assembly, SCP, verification
    eps_mps: float
    max_iterations: int
    notes: list[str] = field(default_factory=list)
    clarabel_setup_time_s: float = 0.0  # building Clarabel solvers (ordering, symbolic factor) on this grid
    coarse: "Result | None" = field(default=None, repr=False)  # continuation: the coarser solve
    evaluate_reference: bool = field(default=True, repr=False)  # False: a level whose reference is not driven
    # the last convex solve of a converged SCP: where the sensitivities are taken
    dual_point: DualPoint | None = field(default=None, repr=False)
    # traffic signals: which green windows were chosen and how they were met (apps/signals/)
    signal_report: SignalReport | None = field(default=None, repr=False)
    _reference: Evaluation | None = field(default=None, repr=False, init=False)
    _sensitivities: Sensitivities | None = field(default=None, repr=False, init=False)
    # (keys, sensitivities) computed beside the exact re-drive (``ScpSolver.run(sensitivities=)``;
    # keys None: all of them)
    _ahead: tuple | None = field(default=None, repr=False, init=False)
    # the reference's exact drive on a thread beside the solve (``solve(..., summary_ahead=True)``)
    _reference_ahead: ReferenceAhead | None = field(default=None, repr=False, init=False)

    @property
    def sensitivities(self) -> Sensitivities | None:
        """Marginal objective per second of each interval's budget and per unit of each
        component size and charger, the derivative of the SCP's fixed point (see
        ``sensitivity.py``); computed on first use (one KKT factorisation and a few
        re-assemblies), None if the SCP did not converge."""
        if self._sensitivities is None and self._ahead is not None and self._ahead[0] is None:
            self._sensitivities = self._ahead[1]  # all of them, beside the re-drive (None if that raised)
        if self._sensitivities is None and self.converged and self.dual_point is not None:
            self._sensitivities = sensitivities(self.grid, self.vehicle, self.dual_point)
        return self._sensitivities

    def sensitivities_of(self, keys) -> Sensitivities | None:
        """Only the sizes ``keys`` (budgets always): a sizing step needs its sizes' alone,
        and each costs two re-assemblies."""
        if self._sensitivities is not None:
            return self._sensitivities
        if self._ahead is not None and self._ahead[1] is not None and (self._ahead[0] is None or set(keys) <= self._ahead[0]):
            return self._ahead[1]
        if not (self.converged and self.dual_point is not None):
            return None
        return sensitivities(self.grid, self.vehicle, self.dual_point, keys=keys)

    @property
    def reference(self) -> Evaluation:
        """The reference profile driven exactly, for the comparison columns. Computed on
        first use (it costs one more exact re-drive), so a caller that only needs the
        optimum, e.g. a sizing loop, does not pay for it; ``solve_time_s`` excludes it."""
        if self._reference is None:
            if self._reference_ahead is not None and self.evaluate_reference:
                self._reference = self._reference_ahead.result()
            elif self.evaluate_reference:
                self._reference = evaluate_profile(self.grid, self.vehicle, self.reference_v_mps)
            else:
                self._reference = Evaluation(v_mps=self.reference_v_mps, drivable=False,
                                             reason="not evaluated (a continuation level: only its speed is used)")
        return self._reference

    @property
    def iterations(self) -> int:
        return len(self.history)

    @property
    def verified(self) -> bool:
        return self.optimum.verified

    @property
    def ok(self) -> bool:
        """Converged and verified: the only state reported as a success."""
        return self.converged and self.verified

    # -- profile on the node grid
    @property
    def distance_m(self) -> np.ndarray:
        return self.grid.s_m + self.grid.route.stop_positions_m[0]

    @property
    def speed_mps(self) -> np.ndarray:
        return self.optimum.v_mps

    def arrival_times_s(self) -> np.ndarray:
        """Time at each node (arrival; dwell at a stop is added after it). Where the bus
        keeps its timetable (a recorded trip's, or a route with signals, whose timings are
        on its clock), time an interval leaves unused is spent standing at the stop it ends at."""
        g, v = self.grid, self.optimum.v_mps
        return node_times_s(g, v, schedule_dwell_s(g, v) if g.route.keeps_timetable else None)

    def summary(self, reference: bool = True, sensitivities: bool | None = None) -> dict:
        """Figures, times, history and verification; ``reference=False`` leaves out the
        reference column (and its exact re-drive: sweeps need only the optimum), and the
        sensitivities unless ``sensitivities`` says otherwise."""
        out = {
            "route": self.grid.route.name,
            "status": self.status,
            "converged": self.converged,
            "iterations": self.iterations,
            "verified": self.verified,
        }
        fig = figures(self.grid, self.vehicle, self.optimum)
        out["max_violation"] = fig.pop("max_violation", None)
        fig.pop("verified", None)
        out.update(fig)
        out.update(
            stop_arrival_times_s=self.arrival_times_s()[self.grid.stop_nodes].tolist(),
            nodes=self.grid.n_nodes,
            ds_m=float(np.mean(self.grid.ds_m)),
            solve_time_s=self.solve_time_s,
            assembly_time_s=self.assembly_time_s,
            # every Clarabel solve() of this grid in solve_time_s: SCP iterations and the
            # optimum's exact re-drive (the reference's re-drive is timed on its own)
            clarabel_time_s=float(sum(it.solve_time_s for it in self.history) + self.optimum.clarabel_time_s),
            # Clarabel's set-up of those solvers (outside solve(), inside solve_time_s)
            clarabel_setup_time_s=float(self.clarabel_setup_time_s + self.optimum.clarabel_setup_time_s),
            evaluation_time_s=float(self.optimum.solve_time_s),

            update_time_s=float(sum(it.update_time_s for it in self.history)),
            eps_mps=self.eps_mps,
            notes=self.notes,
            history=[it.__dict__ for it in self.history],
            continuation=self._levels(),
            verification=[
                {"check": c.name, "violation": c.violation, "unit": c.unit, "tolerance": c.tolerance,
                 "ok": c.ok, "where_m": c.where_m}
                for c in (self.optimum.verification.checks if self.optimum.verification else [])
            ],
        )
        if self.signal_report is not None:
            out["signals"] = self.signal_report.summary()
        if reference if sensitivities is None else sensitivities:
            sens = self._beside_reference(lambda: self.sensitivities) if reference else self.sensitivities
            out["sensitivities"] = {} if sens is None else sens.as_dict()
        if reference:
            out.update(reference=figures(self.grid, self.vehicle, self.reference),
                       reference_evaluation_time_s=float(self.reference.solve_time_s))
        return out

    def _beside_reference(self, work):
        """``work()`` while the reference is re-driven on a thread (``ReferenceAhead``, read
        back by ``reference``): that re-drive is one Clarabel solve, which releases the GIL,
        and the sensitivities (the work here) are re-assemblies and an adjoint, so on a free
        core the summary takes the longer of the two instead of their sum (at 2 m on the
        built-in line about 1.3 s less)."""
        if (self._reference is None and self._reference_ahead is None and self._sensitivities is None
                and self.converged and self.evaluate_reference):
            self._reference_ahead = ReferenceAhead(self.grid, self.vehicle, self.reference_v_mps)
        return work()

    def _levels(self) -> list[dict]:
        """Coarser solves of the continuation, coarsest first (empty without one)."""
        levels, r = [], self.coarse
        while r is not None:
            levels.insert(0, {"nodes": r.grid.n_nodes, "ds_m": float(np.mean(r.grid.ds_m)), "iterations": r.iterations,
                              "converged": r.converged, "clarabel_time_s": float(sum(i.solve_time_s for i in r.history))})
            r = r.coarse
        return levels

    def profile_table(self) -> dict[str, np.ndarray]:
        """Columns of the node-grid CSV. Segment quantities (powers averaged over the
        segment, torques) sit on the row of the node where the segment starts; the last
        row has none (NaN)."""
        g, veh, ev = self.grid, self.vehicle, self.optimum
        v = ev.v_mps
        dt = segment_times_s(g, v)
        ratio = veh.wheel_radius_m / veh.final_gear_ratio

        def seg(values):
            return np.append(values, np.nan)

        cols = {
            "distance_m": self.distance_m,
            "time_s": self.arrival_times_s(),
            "speed_kmh": v * 3.6,
            "speed_limit_kmh": g.v_max_mps * 3.6,
            "stop": g.is_stop.astype(int),
        }
        if ev.drivable:
            cols.update(
                battery_energy_kwh=ev.battery_j / KWH_J,
                egu_power_kw=seg(ev.f_g_n * g.ds_m / dt / 1e3),
                battery_power_kw=seg(ev.f_b_n * g.ds_m / dt / 1e3),
                em_torque_nm=seg(ev.f_m_n * ratio),
                brake_torque_nm=seg((ev.f_m_n - ev.f_t_n) * ratio),
            )
        return cols


def _table_reference(self) -> np.ndarray:
    """The profile of the table's reference column; a callable given for it (a sizing loop's
    automatic reference, which its start from the last optimum does not need) is called on
    first use."""
    v = self.__dict__["_table_reference_v"]
    if callable(v):
        v = self.__dict__["_table_reference_v"] = np.asarray(v())
    return v


def _set_table_reference(self, v) -> None:
    self.__dict__["_table_reference_v"] = v


Result.reference_v_mps = property(_table_reference, _set_table_reference)  # after @dataclass: its __init__ sets it


def node_times_s(grid: Grid, v: np.ndarray, dwell_s: np.ndarray | None = None) -> np.ndarray:
    """Arrival time at every node, dwell at earlier stops included."""
    dt = segment_times_s(grid, v)
    dwell_after = np.zeros(grid.n_nodes)
    dwell_after[grid.stop_nodes] = grid.dwell_s if dwell_s is None else dwell_s
    t = np.zeros(grid.n_nodes)
    t[1:] = np.cumsum(dt + dwell_after[:-1])
    return t


def schedule_dwell_s(grid: Grid, v: np.ndarray) -> np.ndarray:
    """Dwell at each stop plus the time the interval arriving there leaves unused of its
    budget: waiting there keeps every departure on the timetable (``model/stops.py``)."""
    return stop_events(grid, timetable=True).standing_s(segment_times_s(grid, v))


def time_cycle(grid: Grid, v: np.ndarray, step_s: float = 1.0, keep_schedule: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The profile as a time-domain cycle ``(time_s, speed_mps)`` sampled every ``step_s``.

    Between nodes the acceleration is constant, so speed is linear in time and linear
    interpolation is exact; at every stop the speed stays 0 for its dwell time. With
    ``keep_schedule``, time an interval leaves unused of its budget is spent waiting at the
    stop it arrives at, so departures keep the timetable (budgets plus dwell).

    The samples are then moved so that the distance a simulator integrates from them (the
    trapezoid) is each stop's position wherever the bus stands (:func:`land_on_stops`):
    sampled at 1 Hz, the corners at arrival and departure and the kinks at nodes left it
    up to 0.3 m off, so a replayed halt at a red signal stood past its line.
    """
    stop_dwell = schedule_dwell_s(grid, v) if keep_schedule else grid.dwell_s.astype(float)
    t_arr = node_times_s(grid, v, stop_dwell)
    dwell = np.zeros(grid.n_nodes)
    dwell[grid.stop_nodes] = stop_dwell
    t_dep = t_arr + dwell
    has_dwell = dwell > 0
    # points: arrival at every node, plus departure after a dwell
    times = np.concatenate([t_arr, t_dep[has_dwell]])
    speeds = np.concatenate([v, v[has_dwell]])
    order = np.argsort(times, kind="stable")
    times, speeds = times[order], speeds[order]
    t_end = times[-1]
    grid_t = np.arange(0.0, np.floor(t_end / step_s) * step_s + step_s / 2, step_s)
    if grid_t[-1] < t_end - 1e-9:
        grid_t = np.append(grid_t, grid_t[-1] + step_s)  # last sample at rest after arrival
    sampled = np.interp(grid_t, times, speeds, right=0.0)
    stops = grid.stop_nodes
    depart = t_dep[stops]
    depart[-1] = np.inf  # at rest after the last arrival
    return grid_t, land_on_stops(grid_t, sampled, t_arr[stops], depart, grid.positions_m[stops])


def land_on_stops(t: np.ndarray, v: np.ndarray, arrive_s: np.ndarray, depart_s: np.ndarray,
                  position_m: np.ndarray) -> np.ndarray:
    """Speeds ``v`` at times ``t`` moved so that the trapezoid of every stretch driven
    between two stops, from the last sample standing at one to the first standing at the
    next, is the distance between them (``arrive_s``, ``depart_s``: when the bus stands at
    each stop; ``position_m``: where).

    The correction of a stretch is one shift of speeds. Lowering them (a trapezoid too
    long) shifts every sample of the stretch: inner accelerations stay, and the launch and
    the arrival only soften. Raising them would steepen the launch from rest and the last
    braking step, where an optimum sits at its limits (route 91 with its signals, shifted
    whole: 0.3 % over the EM torque at a departure; raised between its peaks, a fuel-cell
    bus on Braunschweig went over its service braking), so a raise shifts only a run that
    the bus enters without speeding up and leaves without slowing down (:func:`_peak_run`),
    and a stretch without one (it only speeds up, then slows down) keeps its samples and
    the interpolation's miss of the stop. Where lowering the speeds would bring a sample to rest, the stretch is
    scaled down instead, which only softens every step. (Measured on the cycles shipped: scaling every stretch, up
    where the trapezoid falls short, made 8 samples of Braunschweig's filtered cycle
    unfollowable; shifts weighted down at low speed 3; this none.) A stop the bus stands at
    for less than a step, between two samples, has no standing sample: its stretch runs on
    to the next stop, whose position is still met."""
    v = np.array(v, dtype=float)
    standing = v == 0.0
    stop_of = np.full(t.size, -1)
    for k in range(arrive_s.size):
        stop_of[standing & (t >= arrive_s[k] - 1e-9) & (t <= depart_s[k] + 1e-9)] = k
    moving = np.flatnonzero(~standing)
    if not moving.size:
        return v
    # stretches: runs of moving samples, each between two standing samples
    breaks = np.flatnonzero(np.diff(moving) > 1)
    for first, last in zip(np.concatenate([[moving[0]], moving[breaks + 1]]), np.concatenate([moving[breaks], [moving[-1]]])):
        a, b = first - 1, last + 1
        if a < 0 or b >= t.size or stop_of[a] < 0 or stop_of[b] < 0 or stop_of[b] <= stop_of[a]:
            continue  # not between two stops the bus stands at
        target = position_m[stop_of[b]] - position_m[stop_of[a]]
        span = slice(a, b + 1)
        area = float(np.sum(0.5 * (v[span][1:] + v[span][:-1]) * np.diff(t[span])))
        run = (first, last) if area > target else _peak_run(v, first, last)
        if run is None:  # a raise would steepen an acceleration or a braking: keep the samples
            continue
        lo, hi = run
        shift = (area - target) / float(np.sum(0.5 * (t[lo + 1:hi + 2] - t[lo - 1:hi])))
        if shift < np.min(v[lo:hi + 1]):
            v[lo:hi + 1] -= shift
        else:  # lowering by the shift would stop the bus at a sample: scale down instead
            v[first:last + 1] *= target / area
    return v


def _peak_run(v: np.ndarray, first: int, last: int) -> tuple[int, int] | None:
    """Where a raise of the moving stretch ``first..last`` goes: from the first sample the
    bus reaches without speeding up (the step into it does not rise) to the last it leaves
    without slowing down (the step out of it does not fall). Raised, only those two steps
    change, from not accelerating to a little and from not braking to a little: no step of
    a launch, of an acceleration or of a braking at its limit. None where the stretch has
    no such run (it only speeds up, then slows down)."""
    steps = np.diff(v[first:last + 1])  # step k leads from sample first + k to first + k + 1
    entered = np.flatnonzero(steps <= 0.0)
    left = np.flatnonzero(steps >= 0.0)
    if not entered.size or not left.size:
        return None
    lo, hi = first + int(entered[0]) + 1, first + int(left[-1])
    return (lo, hi) if lo <= hi else None
