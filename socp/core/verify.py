"""Independent re-check of a result against the exact nonlinear model (DESIGN.md Sec. 5).

Given node speeds and per-segment forces (SI), it recomputes at the *true* speed: omega at
every node, EM torque and power limits, EGU and battery power limits, the power balance
with the true battery loss, the battery energy by exact integration (window and charge
balance), the schedule and the speed limits, and the fuel. Every check reports its largest
violation, where it occurs and its tolerance; a result passes only if all of them hold.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import Grid, Vehicle
from ..model.physics import distance_mean_speed, em_node_forces_n, segment_times_s, traction_force_n

# One table of tolerances, relative to the rating named with each (DESIGN.md: a result the
# check rejects is never reported as a success). Interior-point tolerance is 1e-8 in scaled
# units, so 1e-5 of a rating is far below anything physical yet well above solver noise.
REL_TOL = 1e-5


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
    fuel_j: float  # fuel energy recomputed exactly
    time_s: np.ndarray = field(repr=False)  # exact segment times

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


def verify(grid: Grid, vehicle: Vehicle, v: np.ndarray, f_m: np.ndarray, f_g: np.ndarray, f_b: np.ndarray,
           battery_start_j: float) -> Verification:
    """Check node speeds ``v`` (m/s) and segment forces ``f_m, f_g, f_b`` (N) exactly."""
    veh = vehicle
    s_node = grid.s_m + grid.route.stop_positions_m[0]
    s_seg = s_node[:-1] + 0.5 * grid.ds_m
    checks: list[Check] = []

    def add(name, excess, unit, scale, where):
        viol, at = _worst(np.asarray(excess, float), where)
        checks.append(Check(name, viol, unit, REL_TOL * scale, at))

    moving = ~grid.is_stop
    vmax_scale = float(np.max(grid.v_max_mps))
    add("stops (speed at a stop)", np.abs(v[grid.is_stop]), "m/s", vmax_scale, s_node[grid.is_stop])
    add("speed limit", (v - grid.v_max_mps)[moving], "m/s", vmax_scale, s_node[moving])
    add("minimum speed", (grid.v_min_mps - v)[moving], "m/s", vmax_scale, s_node[moving])

    if np.isfinite(veh.decel_max_mps2):
        decel = (v[:-1] ** 2 - v[1:] ** 2) / (2 * grid.ds_m)
        add("deceleration limit", decel - veh.decel_max_mps2, "m/s^2", veh.decel_max_mps2, s_seg)
    f_t = traction_force_n(veh, grid, v * v)
    f_scale = veh.em_force_max_n
    add("brake force >= 0 (F_M >= F_t)", f_t - f_m, "N", f_scale, s_seg)
    f_m_nodes = em_node_forces_n(veh, v, f_m)  # the EM force at both end nodes
    ratio = veh.wheel_radius_m / veh.final_gear_ratio
    torque_hi = np.maximum(*f_m_nodes) * ratio
    torque_lo = np.minimum(*f_m_nodes) * ratio
    add("EM torque max", torque_hi - veh.em_torque_max_nm, "Nm", veh.em_torque_max_nm, s_seg)
    add("EM torque min", veh.em_torque_min_nm - torque_lo, "Nm", veh.em_torque_max_nm, s_seg)

    # pointwise limits at both end nodes of every segment, at the exact omega
    v0, v1 = v[:-1], v[1:]
    rated = max(veh.egu_power_max_w, veh.battery_power_max_w, veh.em_power_max_w)
    for name, f0, f1, lo, hi in (
        ("EM power", f_m_nodes[0], f_m_nodes[1], veh.em_power_min_w, veh.em_power_max_w),
        ("EGU power", f_g, f_g, 0.0, veh.egu_power_max_w),
        ("battery power", f_b, f_b, veh.battery_power_min_w, veh.battery_power_max_w),
    ):
        p = np.maximum(f0 * v0, f1 * v1), np.minimum(f0 * v0, f1 * v1)
        add(f"{name} max", p[0] - hi, "W", rated, s_seg)
        add(f"{name} min", lo - p[1], "W", rated, s_seg)
    add("EGU force >= 0", -f_g, "N", f_scale, s_seg)
    eta = veh.em_efficiency
    demand = np.maximum(eta * f_m, f_m / eta)
    shortfall = np.zeros_like(f_m)
    for vn in (v0, v1):
        loss = veh.battery_resistance_ohm * vn * f_b**2 / veh.battery_voltage_v**2
        shortfall = np.maximum(shortfall, vn * (demand + loss - f_g - f_b))
    add("power balance (EGU + battery >= EM + loss)", shortfall, "W", rated, s_seg)

    # battery energy: dE_B/ds = -F_B exactly, since F_B is constant on a segment
    e_b = battery_start_j - np.concatenate([[0.0], np.cumsum(grid.ds_m * f_b)])
    e_scale = veh.battery_energy_max_j
    add("battery energy max", e_b - veh.battery_energy_max_j, "J", e_scale, s_node)
    add("battery energy min", veh.battery_energy_min_j - e_b, "J", e_scale, s_node)
    add("battery charge balance", np.array([abs(e_b[-1] - e_b[0])]), "J", e_scale, s_node[-1:])

    dt = segment_times_s(grid, v)
    t_int = grid.interval_sums(dt)
    add("schedule", t_int - grid.budget_s, "s", float(np.max(grid.budget_s)), s_node[grid.stop_nodes[1:]])

    fuel = (veh.fuel_a0_w * dt + veh.fuel_a1 * f_g * grid.ds_m
            + veh.fuel_a2_per_w * f_g**2 * grid.ds_m * distance_mean_speed(v))
    fuel_j = float(np.sum(fuel)) if np.all(np.isfinite(fuel)) else float("inf")
    return Verification(checks=checks, fuel_j=fuel_j, time_s=dt)
