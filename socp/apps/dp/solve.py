"""Dynamic-programming reference on the *original* (non-convexified) discrete problem.

How good is the convexification (docs/method.md, section 8)? This module solves the same discrete
problem as the SCP (same distance grid ``model.make_grid(route, ds)``, same vehicle, same
schedule) by dynamic programming, with every limit and loss evaluated exactly at the true
speed, so the two optima can be compared. Nothing is convexified or linearised:

* Stages are the nodes; the states are the speed (kinetic energy z = v^2) and the battery
  energy relative to the start, ``Delta = E_B - E_B(0)``. The value function is stored on
  speed levels per node (``n_speed`` uniform levels from 0 to the route's top speed limit,
  kept between the node's ``v_min`` and ``v_max``, plus ``v_max`` and ``v_min`` themselves;
  0 at stops) times a uniform grid of ``n_battery`` points over
  ``[-battery_range, +battery_range]``, and interpolated linearly in z and in Delta.
* For a pair of node speeds (v_k, v_k+1) everything but the battery force follows exactly
  (``kernels.segment``): ``F_t`` (Euler step, drag at the segment mean of v^2, as
  ``model.physics``); the mean EM force ``F_M = max(F_t, EM lower bound)`` (the brakes take
  the rest; a larger F_M never helps since the power balance is an inequality) and its
  feasibility ``F_t <= EM upper bound``, the bounds being the torque and P/omega limits at
  both end nodes at their exact omega, on the node force ``F_M -+ D (z_k+1 - z_k) / 2``
  (as ``model.physics.em_force_bounds_n`` and ``socp.core.verify``); the deceleration
  limit; the demand ``y = max(eta F_M, F_M / eta)``; the time ``2 ds / (v_k + v_k+1)``.
* Controls: the next speed and F_B. The next speed is any level of the next node or one of
  the exact off-grid targets coasting (F_t = 0: the kink of the EM cost), traction limit,
  deceleration limit and (forward pass) holding the speed; without them a speed grid can
  only approximate coasting by alternating traction and regeneration, which costs fuel in
  proportion to the level spacing. F_B is continuous: ``F_G = max(0, y + R vf F_B^2 / V^2 - F_B)``
  (surplus may be dumped), battery and EGU power limits at ``vf``, the faster end node (the
  pointwise limits at both nodes); fuel ``a0 dt + a1 F_G ds + a2 F_G^2 ds vbar`` with ``vbar``
  the distance-mean speed (``model.physics.distance_mean_speed``). F_B is optimised per state
  exactly against the next value function (convex inside each interpolation cell).
* The result is produced by a forward pass from rest with Delta = 0 in which both states are
  continuous (no rounding to the grid): each step re-optimises against the interpolated
  value function from the exact current state. So the DP's profile and power split are an
  exact, drivable solution of the original problem, checked by ``socp.core.verify``.
* Charge balance ``E_B(end) = E_B(0)``: by an exact penalty. The value function at the last
  node is 0 for ``Delta_N >= 0`` (a surplus can be dumped: F_B raised within its limits,
  which never costs fuel) and ``charge_penalty(vehicle) * (-Delta_N)`` for a deficit, more
  than any way of making it up costs. (A hard wall, +inf for ``Delta_N < 0``, is worse on a
  grid: interpolation next to +inf is +inf, which loses up to a cell of the battery range
  and biased the fuel by percents.) The forward pass ends within a fraction of a cell of
  ``Delta_N = 0``; the gap is closed exactly (``_balance_charge``: surplus dumped, deficit
  charged where it costs least) and reported as ``end_gap_j``.
* Battery window: ``|Delta| <= battery_range`` on the grid. The default range is half the
  window width W, which makes every DP profile window-feasible (its swing is at most W)
  and is a restriction of the problem; ``battery_range = W`` is a relaxation instead, and
  the swing is then checked. ``range_touched`` says whether the result reaches the bound.
* Time budgets: a Lagrange multiplier ``mu_j`` (W, i.e. J of fuel per s) per interval adds
  ``mu_j dt`` to every segment cost of interval j, so no time state is needed. The smallest
  multipliers whose profile meets every budget are found by bracketing (doubling from
  2 a0) and bisection, all intervals at once, each bracket updated from its own interval's
  time; bisection stops when a bracket is narrower than ``mu_rtol`` times its upper end or
  its interval's time is within ``time_tol_s`` of the budget. The battery couples the
  intervals, so the upper ends are then checked together and raised where late. Every
  profile evaluated is exact and drivable; the result is the one of least fuel among those
  that meet all budgets. On a grid the time is a step function of mu: some slack (budget
  minus time) remains; it is reported, with ``mu * slack`` as its first-order fuel cost.

Two fuels are reported for the DP speed profile, both verified with ``socp.core.verify``: the
DP's own power split (``fuel_own_split_mj``) and the optimal exact power split re-solved
for the same speed profile by ``socp.evaluate.evaluate_profile`` (``fuel_mj``), which is
what the SCP result reports for its own profile (``Result.summary()["fuel_mj"]``). A third,
``fuel_stretched_mj``, drives the DP profile slowed per interval to use its budget exactly
(``stretch_to_budgets``): a post-processing, not the DP, that shows how much of the gap
is the multipliers' slack.

Every powertrain (issue 30). The DP stage of each (``socp/apps/powertrains/``) gives the
generator's limit and fuel curve to the kernels (none on a battery-electric bus; the fuel
cell's hydrogen curve is the generator's), the exact penalty of a deficit, the scale of the
time multipliers and whether it needs the battery state. The objective, in J, is the fuel
plus the battery energy used valued as the SCP values it (``Powertrain.battery_value``: 0
where charge-sustaining, the battery energy itself on a battery-electric bus, its grid price
in fuel on the plug-in), so the last node's value is
``battery_value * (drain - Delta_N) + penalty * max(0, target - (Delta_N - drain))`` with the
end target 0 (charge-sustaining) or the end floor less the start charge, and ``drain`` what
the last stop's dwell takes. Where the start charge is given (plug-in, battery-electric) the
battery grid spans ``[max(E_min - E_0, -reach down), min(E_max - E_0, reach up)]`` with
Delta = 0 on it: the window itself where the reach does not stop short of it. The
auxiliary load is drawn while driving (``P_aux dt / ds`` in the demand) and at every stop's
dwell, by the battery alone (taken from Delta as the bus leaves the stop, the last stop's in
the end value; the window holds after it); the payload of each interval is in the mass of
its segments (``kernels.py``). A battery-electric bus whose window cannot bind
(:func:`battery_reach`: an a-priori bound on how far the battery can rise above its start,
from the route's road work, and fall, from the discharge limit and the budgets) needs only
the speed state: the battery covers the demand with the smallest feasible force, and a
move's cost is its battery energy (``kernels.backward_speed``); where it might bind, the
battery state is kept (the generator's kernels with no generator). The gap of
``compare`` is on each powertrain's own objective, its headline figure
(``socp/io/powertrains``: fuel MJ, hydrogen kg, battery energy kWh, energy cost EUR).
Routes that keep a timetable (their waits' drain depends on the driving time) or have
arrive-by times (a bound over several intervals) are refused.

Cost: ``O(N * levels * reachable levels * n_battery)`` per DP pass, times the number of
multiplier evaluations (~15); ``O(N * levels * reachable levels)`` for the speed-only DP.
Meant for short routes (one to three intervals).
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ...model import Grid, Route, Vehicle, make_grid
from ...model.physics import drag_coefficient_n_per_m2s2, road_deviation_n, road_force_n, segment_times_s
from ...model.units import KWH_J

from ...core.evaluate import Evaluation, evaluate_profile, figures
from ...core.reference import check_schedule
from ...core.tight_split import tightened_em_force_n
from ...core.verify import verify
from ...defaults import DEFAULT_DS_M
from ...errors import InfeasibleError, InputError
from ...io import powertrains as words
from .. import powertrains
from . import kernels as K
from .grid import DEFAULT_N_BATTERY, DEFAULT_N_SPEED
from .result import DPResult

DEFAULT_MU_RTOL = 1e-3
DEFAULT_TIME_TOL_S = 0.01


def stretch_to_budgets(grid: Grid, v: np.ndarray) -> np.ndarray:
    """Node speeds slowed by the factor t_j / T_j on each interval j, so that every interval
    takes exactly its budget (times scale as 1/speed). Slower is always drivable here: forces
    and powers shrink, the deceleration shrinks by the square; only a minimum speed could be
    violated, and intervals with one are left alone. A post-processing of the DP profile
    that removes the slack the time multipliers leave on a grid (module docstring)."""
    times = grid.interval_sums(segment_times_s(grid, v))
    factor = np.minimum(times / grid.budget_s, 1.0)
    node_interval = np.concatenate([grid.interval, [grid.n_intervals - 1]])
    out = v * factor[node_interval]
    for j in range(grid.n_intervals):  # nodes of interval j (a stop between two has v = 0 anyway)
        nodes = node_interval == j
        if np.any(out[nodes] < grid.v_min_mps[nodes] - 1e-12):
            out[nodes] = v[nodes]
    return out


def _stage(vehicle: Vehicle):
    """The DP stage of the vehicle's powertrain (``powertrains/``), or InputError."""
    stage = powertrains.of(vehicle).dp_stage
    if stage is None:
        modelled = ", ".join(p.powertrain.name for p in powertrains.APPS.parts() if p.dp_stage is not None)
        raise InputError(f"the DP check models the powertrains with a DP stage ({modelled}); got powertrain "
                         f"{vehicle.powertrain!r}")
    return stage


def _params(vehicle: Vehicle) -> np.ndarray:
    p = np.empty(K.N_PARAMS)
    p[K.M_EFF] = vehicle.effective_mass_kg
    p[K.DRAG] = drag_coefficient_n_per_m2s2(vehicle)
    p[K.FM_MIN] = vehicle.em_force_min_n
    p[K.FM_MAX] = vehicle.em_force_max_n
    p[K.PM_MIN] = vehicle.em_power_min_w
    p[K.PM_MAX] = vehicle.em_power_max_w
    p[K.ETA] = vehicle.em_efficiency
    p[K.PB_MIN] = vehicle.battery_power_min_w
    p[K.PB_MAX] = vehicle.battery_power_max_w
    p[K.CR] = vehicle.battery_resistance_ohm / vehicle.battery_voltage_v**2
    p[K.DECEL] = vehicle.decel_max_mps2
    p[K.AUX] = vehicle.auxiliary_power_w
    _stage(vehicle).params(vehicle, p)  # the generator's limit and fuel curve (zeros without one)
    return p


def stop_drains_j(grid: Grid, vehicle: Vehicle) -> np.ndarray:
    """Battery energy each stop's dwell takes (J, one per stop): the auxiliary load at
    standstill, supplied by the battery alone with its loss (``Vehicle.dwell_battery_power_w``).
    The DP models routes that keep no timetable, so standing is the dwell alone."""
    return vehicle.dwell_battery_power_w * grid.route.dwell_s.astype(float)


def segment_columns(grid: Grid, vehicle: Vehicle) -> np.ndarray:
    """The kernels' per-segment array (``kernels.ROAD_MEAN`` ... ``DRAIN``): the road
    force's mean and its deviations at the nodes (payload included), the payload, and the
    drain of the stop each segment leaves (the last stop's is the end value's)."""
    drain = np.zeros(grid.n_segments)
    drain[grid.stop_nodes[:-1]] = stop_drains_j(grid, vehicle)[:-1]
    return np.ascontiguousarray(np.column_stack([road_force_n(vehicle, grid), *road_deviation_n(vehicle, grid),
                                                 grid.payload_kg, drain]))


@dataclass(frozen=True)
class Reach:
    """How far the battery can move from its start charge on a route, a priori (J, >= 0):
    ``up_j`` above it at any node, ``down_j`` below it at any node or after a dwell, and
    ``sustained_j`` either way where it must end at its start (charge-sustaining)."""

    up_j: float
    down_j: float
    sustained_j: float


def battery_reach(grid: Grid, vehicle: Vehicle) -> Reach:
    """A-priori bounds on the battery energy relative to the start, from the exact model.

    Down: a segment's battery energy ``F_B ds <= P_Bmax ds / max(v0, v1) <= P_Bmax dt``, the
    driving time at most the budgets' sum, plus every dwell's drain. Up: ``|P_Bmin|`` times
    the budgets' sum; without a generator also ``eta`` times the road's work back to the
    start: ``F_B >= y >= eta F_M`` (the exact power balance, loss and auxiliary load >= 0),
    ``F_M >= F_t`` (brakes), and the sum of ``F_t ds`` up to a node is the kinetic energy
    there (>= 0, every interval starts at rest), the drag (>= 0) and the road force's work,
    so the battery cannot rise above its start by more than ``eta max_k (-sum_{i<k} F_road,i ds_i)``.
    Charge-sustaining: on interval j, what was drawn (charged) since the start must be charged
    (drawn) again before the end, so either way the battery moves no further than the lesser
    of the two power limits times the budgets before and after, the drains added."""
    budget = grid.budget_s.astype(float)
    drain = stop_drains_j(grid, vehicle)
    t = float(np.sum(budget))
    down = vehicle.battery_power_max_w * t + float(np.sum(drain))
    up = abs(vehicle.battery_power_min_w) * t
    if not vehicle.has_generator:
        work_back = -np.concatenate([[0.0], np.cumsum(road_force_n(vehicle, grid) * grid.ds_m)])
        up = min(up, vehicle.em_efficiency * max(0.0, float(np.max(work_back))))
    # up to and including interval j, and from it on (its stops' drains with them)
    before, after = np.cumsum(budget), np.cumsum(budget[::-1])[::-1]
    d_before, d_after = np.cumsum(drain)[:-1], np.cumsum(drain[::-1])[::-1][1:]
    p_dis, p_chg = vehicle.battery_power_max_w, abs(vehicle.battery_power_min_w)
    sustained = float(np.max(np.maximum(np.minimum(p_dis * before + d_before, p_chg * after),
                                        np.minimum(p_chg * before, p_dis * after + d_after))))
    return Reach(up_j=up, down_j=down, sustained_j=sustained)


def needs_battery_state(route_or_grid: Route | Grid, vehicle: Vehicle, ds: float = DEFAULT_DS_M) -> bool:
    """Whether the DP of this bus on this route keeps the battery state (its DP stage decides,
    from :func:`battery_reach`)."""
    grid = route_or_grid if isinstance(route_or_grid, Grid) else make_grid(route_or_grid, ds)
    return not _stage(vehicle).speed_only(vehicle, battery_reach(grid, vehicle))[0]


def speed_levels(grid: Grid, n_speed: int) -> tuple[np.ndarray, np.ndarray]:
    """Speed levels per node, padded: (levels (N+1, L), count per node (N+1,)).

    Uniform levels 0, h, 2h, ... up to the route's top limit (``n_speed`` of them), kept
    where ``v_min <= v < v_max`` at the node, plus the node's own ``v_max`` (and ``v_min``
    when positive) so that driving exactly at a limit is representable. Stops: 0 only.
    """
    if int(n_speed) < 3:
        raise InputError(f"n_speed must be >= 3, got {n_speed!r}")
    base = np.linspace(0.0, float(np.max(grid.v_max_mps)), int(n_speed))
    per_node = []
    for k in range(grid.n_nodes):
        if grid.is_stop[k]:
            per_node.append(np.zeros(1))
            continue
        lo, hi = grid.v_min_mps[k], grid.v_max_mps[k]
        tol = 1e-9 * max(hi, 1.0)
        lv = base[(base >= lo - tol) & (base < hi - tol)]
        extra = [hi] + ([lo] if lo > 0 and not np.any(np.abs(lv - lo) <= tol) else [])
        per_node.append(np.unique(np.concatenate([lv, extra])))
    count = np.array([lv.size for lv in per_node], dtype=np.int64)
    levels = np.zeros((grid.n_nodes, int(count.max())))
    for k, lv in enumerate(per_node):
        levels[k, : lv.size] = lv
    return levels, count


@dataclass
class _Path:
    mu: np.ndarray
    v: np.ndarray  # node speeds
    f_m: np.ndarray
    f_b: np.ndarray
    f_g: np.ndarray
    delta: np.ndarray  # on arrival at each node
    times: np.ndarray
    value: float  # backward value at (rest, Delta = 0)


class _Dp:
    """Arrays of one DP problem; ``run(mu)`` does one backward and one forward pass."""

    def __init__(self, grid: Grid, vehicle: Vehicle, n_speed: int, n_battery: int, n_threads: int,
                 battery_range_j: float | None = None, targets: bool = True, battery_state: bool | None = None):
        self.grid, self.vehicle = grid, vehicle
        self.stage = _stage(vehicle)
        self.p = _params(vehicle)
        self.levels, self.nlev = speed_levels(grid, n_speed)
        self.reach = battery_reach(grid, vehicle)
        speed_only, self.states_note = self.stage.speed_only(vehicle, self.reach)
        if battery_state is not None:
            if not battery_state and not speed_only:
                raise InputError(f"the DP check: this bus needs the battery state: {self.states_note}")
            if battery_state and speed_only:
                self.states_note = "speed and battery energy (asked for; " + self.states_note + ")"
            speed_only = not battery_state
        self.speed_only = bool(speed_only)
        self.drains = stop_drains_j(grid, vehicle)
        self.drain_last = float(self.drains[-1])
        self.value_of_battery = vehicle.kind.battery_value(vehicle)
        self.target = 0.0 if vehicle.charge_sustaining else vehicle.battery_end_min_j - vehicle.battery_start_j
        width = vehicle.battery_energy_max_j - vehicle.battery_energy_min_j
        if self.speed_only:
            self.ne, self.dd, self.d0, self.b0 = 1, 0.0, 0.0, 0
            self.low = self.high = self.range_j = 0.0
            self.artificial = (False, False)
        else:
            n_battery = int(n_battery)
            if n_battery < 3:
                raise InputError(f"n_battery must be >= 3, got {n_battery!r}")
            if n_battery % 2 == 0:
                raise InputError(f"n_battery must be odd (Delta = 0 must be a grid point), got {n_battery}")
            self.ne = n_battery
            if battery_range_j is not None and not 0 < battery_range_j <= width:
                raise InputError(f"battery range must be in (0, {width:g}] J (the window width), got {battery_range_j!r}")
            if vehicle.charge_sustaining:
                # symmetric about the start, which is free: half the window by default (every
                # profile is window-feasible), no more than the battery can move
                if battery_range_j is None:
                    battery_range_j = min(0.5 * width, self.reach.sustained_j)
                self.range_j = float(battery_range_j)
                self.dd = 2.0 * self.range_j / (n_battery - 1)
                self.d0 = -self.range_j
                self.b0 = (n_battery - 1) // 2  # index of Delta = 0
                self.low, self.high = -self.range_j, self.range_j
                self.artificial = (True, True)
            else:
                # the start charge is given: the window relative to it, cut to the reach (or the range asked)
                room_down = vehicle.battery_start_j - vehicle.battery_energy_min_j
                room_up = vehicle.battery_energy_max_j - vehicle.battery_start_j
                down = self.reach.down_j if battery_range_j is None else float(battery_range_j)
                up = self.reach.up_j if battery_range_j is None else float(battery_range_j)
                low, high = -min(down, room_down), min(up, room_up)
                if high - low <= 0:
                    raise InputError("the DP check: the battery cannot move from its start charge "
                                     f"({vehicle.battery_start_j / KWH_J:g} kWh in its window)")
                nb = int(round((n_battery - 1) * (-low) / (high - low)))
                nb = min(max(nb, 1 if low < 0 else 0), n_battery - 1 - (1 if high > 0 else 0))
                na = n_battery - 1 - nb
                self.dd = min(-low / nb if nb else np.inf, high / na if na else np.inf)
                self.d0 = -nb * self.dd
                self.b0 = nb
                self.low, self.high = self.d0, self.d0 + (n_battery - 1) * self.dd
                self.range_j = max(-self.low, self.high)
                self.artificial = (down < room_down, up < room_up)
        self.penalty = self.stage.charge_penalty(vehicle)
        self.ds = np.ascontiguousarray(grid.ds_m, dtype=float)
        # per segment: the road force (mean, deviations at the nodes), payload, a stop's drain (kernels.py)
        self.froad = segment_columns(grid, vehicle)
        self.value = np.empty((grid.n_nodes, self.levels.shape[1], self.ne))
        self.n_threads = max(1, int(n_threads))
        self._pool = ThreadPoolExecutor(self.n_threads) if self.n_threads > 1 else None
        self.n_solves = 0
        self.targets = bool(targets)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()

    def end_value(self, deltas: np.ndarray) -> np.ndarray:
        """The value at the last node for the battery energy ``deltas`` on arrival there (J of
        objective): the battery energy used valued as the objective values it, and an exact
        penalty on a deficit below the end target (module docstring)."""
        if self.drain_last == 0.0 and self.value_of_battery == 0.0 and self.target == 0.0:
            return self.penalty * np.maximum(0.0, -deltas)  # the paper's hybrid: charge balance
        after = deltas - self.drain_last
        return self.value_of_battery * (-after) + self.penalty * np.maximum(0.0, self.target - after)

    def objective_j(self, path: _Path) -> float:
        """The DP's objective of a path's own split (J): fuel, battery energy valued, penalty."""
        after = float(path.delta[-1]) - self.drain_last
        fuel = self.stage.fuel_j(self.vehicle, self.grid, path.v, path.f_g)
        return fuel + self.value_of_battery * (-after) + self.penalty * max(0.0, self.target - after)

    def run(self, mu: np.ndarray) -> _Path:
        g = self.grid
        n = g.n_segments
        mu_seg = np.ascontiguousarray(np.asarray(mu, float)[g.interval])
        value = self.value
        value[-1] = np.inf
        v = np.zeros(n + 1)
        f_m, f_b, f_g = np.zeros(n), np.zeros(n), np.zeros(n)
        delta = np.zeros(n + 1)
        if self.speed_only:
            value[-1, 0, 0] = 0.0  # the battery energy is counted on the way; the drains are constants
            args = (self.levels, self.nlev, self.ds, self.froad, mu_seg, self.p, value, self.targets)
            kernel = K.backward_speed
        else:
            deltas = self.dd * (np.arange(self.ne) - self.b0)  # the grid's points (d0 = -b0 dd)
            # the end: the battery energy used as the objective values it; a deficit at the end
            # costs more than any way of making it up (a surplus of a charge-sustaining bus is
            # free: it can be dumped)
            value[-1, 0] = self.end_value(deltas)
            args = (self.levels, self.nlev, self.ds, self.froad, mu_seg, self.p, self.ne, self.d0, self.dd, value,
                    self.targets)
            kernel = K.backward_stage
        for k in range(n - 1, -1, -1):
            if self._pool is None:
                kernel(k, 0, 1, *args)
            else:
                jobs = [self._pool.submit(kernel, k, t, self.n_threads, *args) for t in range(self.n_threads)]
                for job in jobs:
                    job.result()
        bad = K.forward(self.levels, self.nlev, self.ds, self.froad, mu_seg, self.p, self.ne, self.d0, self.dd, value,
                        self.targets, self.speed_only, v, f_m, f_b, f_g, delta)
        self.n_solves += 1
        if bad >= 0:
            s = g.s_m[bad] + g.route.stop_positions_m[0]
            grid_words = "speed grid" if self.speed_only else "speed/battery grid"
            refine = "n_speed" if self.speed_only else "n_speed / n_battery"
            raise InfeasibleError(
                f"DP: no drivable profile on this {grid_words} from {s:.0f} m on "
                f"(refine {refine}, or the budget is too tight for the grid)"
            )
        dt = segment_times_s(g, v)
        times = g.interval_sums(dt)
        return _Path(np.asarray(mu, float).copy(), v, f_m, f_b, f_g, delta, times, float(value[0, 0, self.b0]))


def charge_penalty(vehicle: Vehicle) -> float:
    """Objective per joule of battery deficit below the end target (J/J), an exact penalty
    (the DP stage's, ``powertrains/``)."""
    return _stage(vehicle).charge_penalty(vehicle)


def _search_multipliers(dp: _Dp, budget: np.ndarray, mu_rtol: float, time_tol_s: float,
                        max_solves: int) -> _Path:
    """Smallest per-interval time multipliers whose DP profile meets every budget."""
    first = dp.run(np.zeros(budget.size))
    feasible = [first] if np.all(first.times <= budget) else []
    lo = np.zeros(budget.size)
    hi = np.zeros(budget.size)
    active = first.times > budget  # intervals whose budget binds
    hi[active] = 2.0 * dp.stage.idle_w(dp.vehicle)
    slack = np.where(active, np.inf, budget - first.times)
    while np.any(active) and not feasible:
        path = dp.run(hi)
        late = active & (path.times > budget)
        if not np.any(late):
            feasible.append(path)
            slack = np.where(active, budget - path.times, slack)
            break
        lo[late] = hi[late]
        hi[late] *= 2.0
        if np.max(hi) > 1e9 or dp.n_solves >= max_solves:
            raise InfeasibleError(
                "DP: no profile on this speed grid meets the time budgets "
                f"(times {np.round(path.times, 2).tolist()} s, budgets {budget.tolist()} s); refine n_speed"
            )
    while dp.n_solves < max_solves:
        open_ = active & (hi - lo > mu_rtol * hi) & (slack > time_tol_s)
        if not np.any(open_):
            break
        mid = hi.copy()
        mid[open_] = 0.5 * (lo[open_] + hi[open_])
        path = dp.run(mid)
        on_time = path.times <= budget
        hi = np.where(open_ & on_time, mid, hi)
        lo = np.where(open_ & ~on_time, mid, lo)
        slack = np.where(open_ & on_time, budget - path.times, slack)
        if np.all(on_time):
            feasible.append(path)
    # Each bracket's upper end met its own interval's budget when it was set, but with the
    # other multipliers of that moment: the battery couples the intervals. Check them
    # together; raise the multipliers of late intervals step by step until all are on time.
    step = 4.0 * mu_rtol
    for _ in range(12):
        if any(np.array_equal(path.mu, hi) for path in feasible):
            break
        path = dp.run(hi)
        late = path.times > budget
        if not np.any(late):
            feasible.append(path)
            break
        hi = np.where(late, hi * (1.0 + step), hi)
        step *= 2.0
    return min(feasible, key=dp.objective_j)


def _own_fuel_j(dp: _Dp, path: _Path) -> float:
    return dp.stage.fuel_j(dp.vehicle, dp.grid, path.v, path.f_g)


def _balance_charge(dp: _Dp, v: np.ndarray, path: _Path, step_j: float = 200.0) -> float:
    """Meet the end target exactly with the DP's own split: ``E_B(end) = E_B(0)`` where
    charge-sustaining (a surplus dumped, a deficit made up), the end floor elsewhere (a
    deficit made up; a surplus is worth its battery energy and stays). Returns the surplus
    (J, > 0; charge-sustaining) or deficit (< 0) the forward pass ended with, after the last
    stop's drain.

    The forward pass re-optimises F_B against an interpolated value function, so it may end
    a little off its target. A surplus is dumped on the last segments (F_B raised within its
    useful range: F_G = max(0, y + c F_B^2 - F_B) does not grow). A deficit is made up by
    lowering F_B (more charging, or less dumping) ``step_j`` at a time on the segment where
    that costs the least fuel (each segment's fuel is convex in F_B, so this greedy is optimal
    up to the step); the fuel it costs is counted by the exact verification. Without a
    generator nothing can make a deficit up: the verification reports it."""
    if dp.speed_only:
        return 0.0
    g = dp.grid
    n = g.n_segments
    seg = [K.segment(v[k], v[k + 1], dp.ds[k], dp.froad[k], dp.p) for k in range(n)]
    gap = float(path.delta[-1])
    if dp.drain_last != 0.0 or dp.target != 0.0:
        gap = gap - dp.drain_last - dp.target
    surplus = gap if dp.vehicle.charge_sustaining else 0.0
    k = n - 1
    while surplus > 0.0 and k >= 0:
        ok, fm, y, c, vbar, dt, lo, hi, r1 = seg[k]
        take = min(surplus, max(0.0, (hi - path.f_b[k]) * dp.ds[k]))
        if take > 0.0:
            path.f_b[k] += take / dp.ds[k]
            path.f_g[k] = K.egu_force(path.f_b[k], y, c)
            path.delta[k + 1:] -= take
            surplus -= take
        k -= 1
    deficit = -gap if dp.vehicle.has_generator else 0.0
    veh = dp.vehicle

    def fuel(k, fb):
        ok, fm, y, c, vbar, dt, lo, hi, r1 = seg[k]
        gk = K.egu_force(fb, y, c)
        return dp.ds[k] * (veh.fuel_a1 * gk + veh.fuel_a2_per_w * vbar * gk * gk)

    while deficit > 1e-9:
        take = min(step_j, deficit)
        best, best_k = np.inf, -1
        for k in range(n):
            lo = seg[k][6]
            fb_new = path.f_b[k] - take / dp.ds[k]
            if fb_new < lo:
                continue
            cost = fuel(k, fb_new) - fuel(k, path.f_b[k])
            if cost < best:
                best, best_k = cost, k
        if best_k < 0:
            break  # cannot be made up: the verification reports the charge balance
        y, c = seg[best_k][2], seg[best_k][3]
        path.f_b[best_k] -= take / dp.ds[best_k]
        path.f_g[best_k] = K.egu_force(path.f_b[best_k], y, c)
        path.delta[best_k + 1:] += take
        deficit -= take
    if not dp.vehicle.has_generator:
        path.f_g[:] = 0.0  # no generator: F_G is nought, not the rounding of y + c F_B^2 - F_B
    return gap if dp.vehicle.charge_sustaining else min(gap, 0.0)


_WARM = False


def warm_up() -> float:
    """Compile the kernels (or load them from numba's cache) on a tiny problem, so that run
    times measure the DP and not the compiler. Returns the time it took (0 once warm)."""
    global _WARM
    if _WARM:
        return 0.0
    start = time.perf_counter()
    from ...model import route_from_mapping

    tiny = route_from_mapping({"stops": [{"position_m": 0.0}, {"position_m": 60.0, "max_time_s": 30.0}],
                               "speed_limit": {"position_m": [0.0], "kmh": [30.0]}})
    grid = make_grid(tiny, 20.0)
    dp = _Dp(grid, Vehicle(), 5, 5, 1)
    dp.run(np.zeros(1))
    _balance_charge(dp, np.zeros(4), _Path(np.zeros(1), np.zeros(4), *(np.zeros(3) for _ in range(3)),
                                             np.zeros(4), np.zeros(1), 0.0))
    # the speed-only kernels (a battery-electric bus whose window cannot bind)
    battery_bus = next((p.powertrain for p in powertrains.APPS.parts()
                        if p.dp_stage is not None and not p.powertrain.has_generator), None)
    if battery_bus is not None:
        bus = Vehicle(**battery_bus.vehicle_defaults())
        speed = _Dp(grid, bus, 5, 5, 1)
        if speed.speed_only:
            speed.run(np.zeros(1))
    _WARM = True
    return time.perf_counter() - start


def solve_dp(route_or_grid: Route | Grid, vehicle: Vehicle | None = None, ds: float = DEFAULT_DS_M, *,
             n_speed: int = DEFAULT_N_SPEED, n_battery: int = DEFAULT_N_BATTERY, battery_range_j: float | None = None,
             mu_rtol: float = DEFAULT_MU_RTOL, time_tol_s: float = DEFAULT_TIME_TOL_S,
             max_solves: int = 60, n_threads: int | None = None, targets: bool = True,
             battery_state: bool | None = None) -> DPResult:
    """Optimal profile of the original discrete problem by dynamic programming, on the
    powertrain's own objective (fuel, hydrogen, battery energy, energy cost).

    Parameters
    ----------
    route_or_grid : Route or Grid
        A route (gridded with ``model.make_grid(route, ds)``) or a grid (``ds`` ignored).
    vehicle : Vehicle, optional
        Defaults to the default bus (``Vehicle()``).
    n_speed : int
        Uniform speed levels from 0 to the top speed limit (each node adds its own limits).
    n_battery : int, odd
        Points of the relative battery-energy grid (unused by the speed-only DP).
    battery_range_j : float, optional
        Charge-sustaining: half-width of that grid, at most the window width W; default
        ``min(W / 2, the battery's reach)`` (a restriction that makes every profile
        window-feasible; W is a relaxation, see the module doc). Start charge given: how far
        the grid reaches below and above the start (cut to the window); default the reach.
    mu_rtol, time_tol_s, max_solves
        Stopping rule of the time-multiplier search (module docstring).
    n_threads : int, optional
        Threads for the backward pass (numba kernels release the GIL); default: all CPUs.
    targets : bool
        Also try the exact off-grid next speeds (coasting, traction and deceleration limits).
    battery_state : bool, optional
        Keep the battery state (True) or not (False) on a bus whose DP stage could do
        without it; default: as the stage decides (a battery-electric bus whose window
        cannot bind: speed only). False where the battery state is needed is an InputError.
    """
    compile_time = warm_up()
    start = time.perf_counter()
    vehicle = vehicle or Vehicle()
    grid = route_or_grid if isinstance(route_or_grid, Grid) else make_grid(route_or_grid, ds)
    if grid.route.signals is not None:
        raise InputError(f"route '{grid.route.name}': the DP check does not model traffic signals (its DP is in "
                         f"distance and speed only); leave out the [[signals]] tables")
    if grid.route.keeps_timetable:
        raise InputError(f"route '{grid.route.name}': the DP check does not model a timetable's waits (what the "
                         "auxiliary load drains while the bus waits depends on its driving time); use a route that "
                         "keeps no timetable")
    if getattr(grid.route, "arrive_by_s", None) is not None and np.any(np.isfinite(grid.route.arrive_by_s)):
        raise InputError(f"route '{grid.route.name}': the DP check does not model arrive-by times (a time bound over "
                         "several intervals; its multipliers price each interval's own budget); give each interval "
                         "a budget of its own (max_time_s) instead")
    _stage(vehicle)  # the powertrains with a DP stage
    check_schedule(grid, vehicle)
    dp = _Dp(grid, vehicle, n_speed, n_battery, n_threads or os.cpu_count() or 1, battery_range_j, targets,
             battery_state)
    try:
        path = _search_multipliers(dp, grid.budget_s, mu_rtol, time_tol_s, max_solves)
    finally:
        dp.close()
    v = path.v
    value_mj = (path.value - float(np.sum(path.mu * path.times))
                + (float(np.sum(dp.drains)) * dp.value_of_battery if dp.speed_only else 0.0)) / 1e6
    end_gap_j = _balance_charge(dp, v, path)
    # the battery energy relative to the start on arrival at every node and after every dwell
    after = path.delta[grid.stop_nodes] - dp.drains
    levels = np.concatenate([path.delta, after]) if np.any(dp.drains) else path.delta
    swing = float(np.max(levels) - np.min(levels))
    width = vehicle.battery_energy_max_j - vehicle.battery_energy_min_j
    if vehicle.charge_sustaining:
        e_start = vehicle.battery_energy_min_j - float(np.min(levels)) + 0.5 * max(width - swing, 0.0)
        touched = bool(np.max(np.abs(levels)) >= dp.range_j * (1 - 1e-9))
    else:
        e_start = vehicle.battery_start_j
        touched = bool((dp.artificial[0] and np.min(levels) <= dp.low * (1 - 1e-9))
                       or (dp.artificial[1] and np.max(levels) >= dp.high * (1 - 1e-9)))
    # the DP's split with what its sources over-cover (quantised F_B, F_G) booked as friction
    f_m = tightened_em_force_n(grid, vehicle, v, path.f_m, path.f_g, path.f_b, {})
    own = verify(grid, vehicle, v, f_m, path.f_g, path.f_b, e_start)
    evaluation = evaluate_profile(grid, vehicle, v)
    fuel = evaluation.verification.fuel_j / 1e6 if evaluation.drivable else float("nan")
    stretched = evaluate_profile(grid, vehicle, stretch_to_budgets(grid, v))
    fuel_stretched = stretched.verification.fuel_j / 1e6 if stretched.drivable else float("nan")
    own_ev = Evaluation(v_mps=v, drivable=True, reason="", f_m_n=f_m, f_g_n=path.f_g, f_b_n=path.f_b,
                        battery_j=own.battery_j, verification=own)
    headline = words.of(vehicle).headline
    unit, kj = words.of(vehicle).objective_unit(vehicle)

    def objective(ev: Evaluation) -> float:
        return float(figures(grid, vehicle, ev)[headline.key]) if ev.drivable else float("nan")

    return DPResult(
        fuel_mj=fuel, fuel_own_split_mj=own.fuel_j / 1e6, value_mj=value_mj, fuel_stretched_mj=fuel_stretched,
        objective=objective(evaluation), objective_own_split=objective(own_ev), objective_stretched=objective(stretched),
        objective_key=headline.key, objective_label=headline.label, objective_unit=headline.unit, v_mps=v,
        f_m_n=f_m, f_g_n=path.f_g, f_b_n=path.f_b, battery_j=own.battery_j,
        interval_times_s=path.times, budget_s=grid.budget_s.copy(), mu_w=path.mu, n_speed=int(n_speed),
        n_battery=0 if dp.speed_only else dp.ne, battery_step_j=dp.dd, battery_range_j=dp.range_j,
        battery_low_j=dp.low, battery_high_j=dp.high, battery_state=not dp.speed_only, states_note=dp.states_note,
        range_touched=touched, max_levels=int(dp.nlev.max()), n_nodes=grid.n_nodes,
        ds_m=float(np.mean(grid.ds_m)), battery_swing_j=swing, end_gap_j=end_gap_j, n_dp_solves=dp.n_solves,
        run_time_s=time.perf_counter() - start, compile_time_s=compile_time, has_generator=vehicle.has_generator,
        objective_per_j=1.0 / (1e3 * kj), own_verification=own, evaluation=evaluation, stretched=stretched, grid=grid,
    )


__all__ = ["DEFAULT_MU_RTOL", "DEFAULT_TIME_TOL_S", "Reach", "battery_reach", "charge_penalty", "needs_battery_state",
           "segment_columns", "solve_dp", "speed_levels", "stop_drains_j", "stretch_to_budgets", "warm_up"]
