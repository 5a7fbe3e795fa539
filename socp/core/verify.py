"""Independent re-check of a result against the exact nonlinear model (docs/method.md, section 6).

Given node speeds and per-segment forces (SI), it recomputes from the route itself at the
*true* speed: omega at every node and breakpoint, EM torque and power limits, EGU and battery power limits, the power balance
with the true battery loss, the battery energy by exact integration (window and charge
balance), the schedule (interval budgets, arrive-by times) and the speed limits, and the fuel. Every check reports its largest
violation, where it occurs and its tolerance; a result passes only if all of them hold.

On purpose, this module shares nothing with what it checks beyond the exact model of
``model/physics.py``: what standing at a stop costs the battery (dwell, the timetable's
waits, the auxiliary drain) is recomputed here from the route (:func:`standing_drain_j`),
not taken from ``model/stops.py``, which the assembly, the evaluation and the re-drive share.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import Grid, Vehicle
from ..model import InputError
from . import stops
from ..model.physics import (
    drag_coefficient_n_per_m2s2, em_force_bounds_n, mean_road_force_n, road_force_at_n, segment_times_s,
)

# One table of tolerances, relative to the rating named with each (docs/method.md: a result the
# check rejects is never reported as a success). Interior-point tolerance is 1e-8 in scaled
# units, so 1e-5 of a rating is far below anything physical yet well above solver noise.
REL_TOL = 1e-5


def rated_power_w(vehicle: Vehicle) -> float:
    """The power rating the tolerance of every power check is relative to."""
    return max(vehicle.egu_power_max_w, vehicle.battery_power_max_w, vehicle.em_power_max_w)


@dataclass
class Check:
    name: str
    violation: float  # largest violation, in `unit` (0 when satisfied)
    unit: str
    tolerance: float
    where_m: float | None  # distance of the worst violation

    @property
    def ok(self) -> bool:
        return self.violation <= self.tolerance

    @property
    def relative(self) -> float:
        return self.violation / self.tolerance * REL_TOL


@dataclass
class Verification:
    checks: list[Check]
    fuel_j: float  # fuel (diesel or hydrogen) energy recomputed exactly; 0 without generator
    time_s: np.ndarray = field(repr=False)  # exact segment times
    battery_j: np.ndarray = field(default=None, repr=False)  # battery energy on arrival at each node
    battery_end_j: float = float("nan")  # after the last stop's dwell
    # per segment: sources less EM demand, auxiliary load and battery loss at the faster node (N)
    balance_slack_n: np.ndarray = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)

    @property
    def max_violation(self) -> float:
        """Largest violation relative to its rating (dimensionless)."""
        return max((c.relative for c in self.checks), default=0.0)

    def failed(self) -> list[Check]:
        return [c for c in self.checks if not c.ok]

    def describe(self) -> str:
        bad = self.failed()
        if not bad:
            return "all checks pass"
        return "; ".join(f"{c.name} violated by {c.violation:.4g} {c.unit} at {c.where_m:.1f} m" for c in bad)


def _worst(values: np.ndarray, s: np.ndarray) -> tuple[float, float | None]:
    if values.size == 0:
        return 0.0, None
    i = int(np.argmax(values))
    return max(float(values[i]), 0.0), float(s[i])


def limit_around(positions: np.ndarray, values: np.ndarray, s: np.ndarray, tightest) -> np.ndarray:
    """A right-continuous step function's values just before and at ``s``, the tighter."""
    right = values[np.clip(np.searchsorted(positions, s, side="right") - 1, 0, None)]
    left = values[np.clip(np.searchsorted(positions, s, side="left") - 1, 0, None)]
    return tightest(left, right)


def _segment_points(grid: Grid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the route is checked on each segment: both end nodes and every breakpoint of
    the route (grade, speed limits) strictly inside it. Returns (segment, fraction, position)."""
    s_node = grid.positions_m
    k = np.arange(grid.n_segments)
    bp = grid.route.breakpoints_m()
    bp = bp[(bp > s_node[0]) & (bp < s_node[-1]) & ~np.isin(bp, s_node)]
    k_bp = np.searchsorted(s_node, bp, side="right") - 1
    seg = np.concatenate([k, k, k_bp])
    frac = np.concatenate([np.zeros(k.size), np.ones(k.size), (bp - s_node[k_bp]) / grid.ds_m[k_bp]])
    pos = np.concatenate([s_node[:-1], s_node[1:], bp])
    return seg, frac, pos


def signal_passing_s(route, positions_m: np.ndarray, s_node: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """When the bus passes each position on the route's timetable (it leaves stop j at the
    budgets and dwells before it): the departure from the stop before plus the exact
    segment times up to the position, which must be a node; at a stop (a halt at a red
    signal), the departure from it."""
    depart = route.timetable_departures_s()
    stops = route.stop_positions_m
    node = np.searchsorted(s_node, positions_m - 1e-9)
    if np.any(np.abs(s_node[np.minimum(node, s_node.size - 1)] - positions_m) > 1e-6):
        raise InputError("every signal must be a node of the grid")
    at_stop = np.isclose(stops[:, None], positions_m[None, :], rtol=0, atol=1e-6)
    j = np.searchsorted(stops, positions_m - 1e-9, side="right") - 1
    first = np.searchsorted(s_node, stops[j] - 1e-9)
    cum = np.concatenate([[0.0], np.cumsum(dt)])
    return np.where(at_stop.any(axis=0), depart[np.argmax(at_stop, axis=0)], depart[j] + cum[node] - cum[first])


@dataclass(eq=False)
class Checks:
    """The list of checks being written, and what a powertrain's sources check with
    (``powertrains.Source.checks``): the vehicle, grid, node speeds, exact segment times,
    the force and power ratings the tolerances are relative to, segment midpoints."""

    checks: list[Check]
    vehicle: Vehicle
    grid: Grid
    v: np.ndarray
    dt: np.ndarray
    f_scale: float
    rated: float
    s_seg: np.ndarray

    def add(self, name, excess, unit, scale, where) -> None:
        viol, at = _worst(np.asarray(excess, float), where)
        self.checks.append(Check(name, viol, unit, REL_TOL * scale, at))

    def power(self, name: str, force: np.ndarray, lo_w, hi_w) -> None:
        """``name max`` and ``name min``: a force constant on a segment, its power extreme at
        an end node (v is monotone there), within ``[lo_w, hi_w]``."""
        v0, v1 = self.v[:-1], self.v[1:]
        p = np.maximum(force * v0, force * v1), np.minimum(force * v0, force * v1)
        self.add(f"{name} max", p[0] - hi_w, "W", self.rated, self.s_seg)
        self.add(f"{name} min", lo_w - p[1], "W", self.rated, self.s_seg)


def standing_drain_j(route, vehicle: Vehicle, dt_interval_s: np.ndarray) -> np.ndarray:
    """Battery energy the auxiliary load takes while the bus stands at each stop (the
    battery alone supplies it at standstill): its dwell, and on a timetable (a recorded
    trip's, or a route with signals) at every stop but the first also what the interval
    before leaves unused of its budget, for the driving time ``dt_interval_s`` of each
    interval. Recomputed here from the route on purpose (module docstring)."""
    standing = route.dwell_s.astype(float).copy()
    if route.keeps_timetable:
        standing[1:] += np.maximum(route.budget_s - dt_interval_s, 0.0)
    return vehicle.dwell_battery_power_w * standing


def arrival_s(route, dt_interval_s: np.ndarray) -> np.ndarray:
    """When the bus arrives at each stop, counted from its departure from the first: the
    driving times ``dt_interval_s`` of the intervals before and the dwells of the stops
    between (arrive_by_s's clock). Recomputed here from the route on purpose (module docstring)."""
    arrive = np.zeros(route.stop_positions_m.size)
    for k in range(1, arrive.size):
        arrive[k] = arrive[k - 1] + (route.dwell_s[k - 1] if k > 1 else 0.0) + dt_interval_s[k - 1]
    return arrive


def charging_s(route, vehicle: Vehicle) -> np.ndarray:
    """How long the bus charges at each stop: where the route has a charger and the battery
    takes grid energy, the dwell less the connection time (never a timetable's wait), else 0.
    Recomputed here from the route on purpose (module docstring)."""
    if route.chargers is None or not vehicle.kind.grid_charged:
        return np.zeros(route.stop_positions_m.size)
    power = route.chargers.at_stops(route.stop_positions_m)
    return np.where(power > 0, np.maximum(route.dwell_s - vehicle.charge_delay_s, 0.0), 0.0)


def verify(grid: Grid, vehicle: Vehicle, v: np.ndarray, f_m: np.ndarray, f_g: np.ndarray, f_b: np.ndarray,
           battery_start_j: float, own: dict | None = None) -> Verification:
    """Check node speeds ``v`` (m/s) and segment forces ``f_m, f_g, f_b`` (N) exactly; ``own``:
    the quantities of the powertrain's own sources (SI, as the assembly's ``Source.values``
    names them), which its accounting (``powertrains/``) checks.

    The route is evaluated itself, never the grid's copy of it: its speed limits, grade
    and budgets at every node and at every breakpoint inside a segment, where the speed
    and the demanded force follow from z = v^2 linear along the segment."""
    veh, route = vehicle, grid.route
    accounting = stops.accounting(grid, veh)  # the powertrain's sources' and the stops' (a charger's)
    own = {} if own is None else own
    s_node = grid.positions_m
    s_seg = s_node[:-1] + 0.5 * grid.ds_m
    checks: list[Check] = []
    c = Checks(checks, veh, grid, v, segment_times_s(grid, v), veh.em_force_max_n, rated_power_w(veh), s_seg)
    add = c.add

    z = v * v
    seg, frac, pos = _segment_points(grid)
    z_pt = z[seg] + frac * (z[seg + 1] - z[seg])
    v_pt = np.sqrt(np.maximum(z_pt, 0.0))
    moving_seg = ~grid.is_stop[:-1] & ~grid.is_stop[1:]
    vmax_pt = limit_around(route.speed_limit_positions_m, route.speed_limit_mps, pos, np.minimum)
    vmax_scale = float(np.max(route.speed_limit_mps))
    add("stops (speed at a stop)", np.abs(v[grid.is_stop]), "m/s", vmax_scale, s_node[grid.is_stop])
    add("speed limit", v_pt - vmax_pt, "m/s", vmax_scale, pos)
    if route.speed_min_mps is not None:
        # the minimum speed holds at moving nodes and inside segments between them (on a
        # segment that ends at a stop the speed must fall to 0)
        node_moving = np.concatenate([~grid.is_stop[:-1], ~grid.is_stop[1:]])
        check = np.concatenate([node_moving, moving_seg[seg[2 * grid.n_segments:]]])
        vmin_pt = limit_around(route.speed_min_positions_m, route.speed_min_mps, pos, np.maximum)
        add("minimum speed", np.where(check, vmin_pt - v_pt, 0.0), "m/s", vmax_scale, pos)

    if np.isfinite(veh.decel_max_mps2):
        decel = (v[:-1] ** 2 - v[1:] ** 2) / (2 * grid.ds_m)
        add("deceleration limit", decel - veh.decel_max_mps2, "m/s^2", veh.decel_max_mps2, s_seg)
    # the demanded wheel force from the route's grade: its segment mean (exact) and its
    # value at every node and breakpoint; the EM force follows it (brakes a constant share)
    grades = route.grade_over(s_node)
    payload = route.payload_kg[grid.interval]  # the route's, per segment of its interval
    road_mean = mean_road_force_n(veh, grades, veh.mass_kg + payload)
    drag = drag_coefficient_n_per_m2s2(veh)
    inertia = (veh.effective_mass_kg + payload) * np.diff(z) / (2 * grid.ds_m)
    f_t = inertia + road_mean + drag * 0.5 * (z[:-1] + z[1:])
    f_t_pt = inertia[seg] + road_force_at_n(veh, route.grade_at(pos), veh.mass_kg + payload[seg]) + drag * z_pt
    f_em_pt = f_m[seg] + f_t_pt - f_t[seg]
    f_scale = c.f_scale
    add("brake force >= 0 (F_M >= F_t)", f_t - f_m, "N", f_scale, s_seg)
    ratio = veh.wheel_radius_m / veh.final_gear_ratio
    add("EM torque max", f_em_pt * ratio - veh.em_torque_max_nm, "Nm", veh.em_torque_max_nm, pos)
    add("EM torque min", veh.em_torque_min_nm - f_em_pt * ratio, "Nm", veh.em_torque_max_nm, pos)
    rated = c.rated
    add("EM power max", f_em_pt * v_pt - veh.em_power_max_w, "W", rated, pos)
    add("EM power min", veh.em_power_min_w - f_em_pt * v_pt, "W", rated, pos)

    # the powertrain's sources (the generator: F_G >= 0 and its power), then the battery's
    # power; forces constant on a segment have their power extreme at an end node
    accounting.checks(c, f_g, own)
    c.power("battery power", f_b, veh.battery_power_min_w, veh.battery_power_max_w)
    v0, v1 = v[:-1], v[1:]
    eta = veh.em_efficiency
    dt = c.dt
    # the auxiliary load over the segment, per metre: P_aux dt / ds (its energy over the distance)
    demand = np.maximum(eta * f_m, f_m / eta) + veh.auxiliary_power_w * dt / grid.ds_m
    shortfall = np.zeros_like(f_m)
    supply = accounting.supply_n(f_g, own)  # the generator's force and the powertrain's own sources'
    for vn in (v0, v1):
        loss = veh.battery_resistance_ohm * vn * f_b**2 / veh.battery_voltage_v**2
        shortfall = np.maximum(shortfall, vn * (demand + loss - supply - f_b))
    add("power balance (generator + battery >= EM + auxiliary + loss)", shortfall, "W", rated, s_seg)
    # ... and no more: what the sources give beyond the EM, the auxiliary load and the loss at
    # the faster node (where the balance binds) would be energy booked nowhere, a battery loss
    # on paper that physics books as friction braking (docs/method.md section 6: relaxed to >=); where
    # the EM is at its upper limit no friction can take it (a full battery wasting energy
    # ahead of a descent): that is left to balance_slack_n, not checked here
    v_fast = np.maximum(v0, v1)
    slack_n = supply + f_b - demand - veh.battery_resistance_ohm * v_fast * f_b**2 / veh.battery_voltage_v**2
    room = f_m < em_force_bounds_n(veh, grid, v)[1] - REL_TOL * f_scale
    add("power balance tight (no energy booked nowhere)", np.where(room, v_fast * slack_n, 0.0), "W", rated, s_seg)

    # battery energy on arrival at every node (dE_B/ds = -F_B exactly, F_B constant on a
    # segment), less each stop's drain while standing; the window holds on arrival and after it
    t_int = grid.interval_sums(dt)
    drain = standing_drain_j(route, veh, t_int)  # a wait from the exact times
    charged = accounting.stop_energy_j(c, own)  # what the sources change there (a charger's)
    if charged is not None:
        drain = drain + charged
    at_segment = np.zeros(grid.n_segments)
    at_segment[grid.stop_nodes[:-1]] = drain[:-1]
    e_b = battery_start_j - np.concatenate([[0.0], np.cumsum(grid.ds_m * f_b + at_segment)])
    after = e_b[grid.stop_nodes] - drain
    # at a charger of the route, standing drains first and the charge comes last: the
    # lowest point is the arrival less all the standing drain but the charging time's
    low = np.where(charging_s(route, veh) > 0, e_b[grid.stop_nodes] - standing_drain_j(route, veh, t_int)
                   + veh.dwell_battery_power_w * charging_s(route, veh), after)
    e_scale = veh.battery_energy_max_j
    at_stops = s_node[grid.stop_nodes]
    add("battery energy max", np.concatenate([e_b, after]) - veh.battery_energy_max_j, "J", e_scale,
        np.concatenate([s_node, at_stops]))
    add("battery energy min", veh.battery_energy_min_j - np.concatenate([e_b, after, low]), "J", e_scale,
        np.concatenate([s_node, at_stops, at_stops]))
    end = after[-1]  # after the last stop's dwell
    if veh.charge_sustaining:
        add("battery charge balance", np.array([abs(end - e_b[0])]), "J", e_scale, s_node[-1:])
    else:
        add("battery start charge", np.array([abs(e_b[0] - veh.battery_start_j)]), "J", e_scale, s_node[:1])
        add("battery end floor", np.array([veh.battery_end_min_j - end]), "J", e_scale, s_node[-1:])

    budgeted = np.isfinite(route.budget_s)  # an interval without a budget: an arrive-by bounds it
    add("schedule", np.where(budgeted, t_int - np.where(budgeted, route.budget_s, 0.0), 0.0), "s",
        float(np.max(route.budget_s[budgeted])) if budgeted.any() else 1.0, s_node[grid.stop_nodes[1:]])
    if route.arrive_by_s is not None:
        late = arrival_s(route, t_int) - route.arrive_by_s
        by = np.isfinite(route.arrive_by_s)
        add("arrive by (arrive_by_s)", late[by], "s", float(np.max(route.arrive_by_s[by])), route.stop_positions_m[by])
    if route.signals is not None:
        sig = route.signals
        passing = signal_passing_s(route, sig.position_m, s_node, dt)
        add("signals passed on green", np.array([sig.outside_s(i, passing[i]) for i in range(sig.n)]), "s",
            float(np.max(sig.cycle_s)), sig.position_m)

    fuel_j = accounting.fuel_j(c, f_g)
    return Verification(checks=checks, fuel_j=fuel_j, time_s=dt, battery_j=e_b, battery_end_j=float(end),
                        balance_slack_n=slack_n)
