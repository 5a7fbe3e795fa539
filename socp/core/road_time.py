"""The road's own minimum driving time: a fact about the route and the vehicle, not a grid.

The fastest the bus can drive an interval, integrated on the road itself in fine steps
(``ROAD_STEP_M``): full traction off the stop, the traction limit at the true speed (EM
torque, EM power, what the sources feed the EM less the auxiliary load: the model's
``Vehicle.wheel_power_max_w``), the road force at the route's grade at each point with the
payload on board, drag at the point's speed, the route's speed limit at the point itself (not
a grid segment's lowest), and braking at the service-braking limit into the next stop and
every limit drop. Nothing of the node grid is used. The grid's own minimum
(``core/reference.py``) is conservative against this: it widens node forces and holds each
segment's acceleration constant (up to ~2 % slower at ds 5 m). So a budget below the
road's minimum is infeasible on any grid; one between the two is a grid's limitation.

API: :func:`fastest_on_road` (the profile of one interval: where, how fast, how soon),
:func:`road_minimum_times_s` (per interval), :func:`earliest_passing_s` (a position inside
an interval, e.g. a traffic signal: the earliest it can be passed after leaving the stop
before).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..model import Route, Vehicle

ROAD_STEP_M = 0.05  # fine steps: the time's discretisation error is far below 1e-4 of it


@dataclass(frozen=True)
class RoadProfile:
    """The fastest drive of one interval on the road: positions (the route's own distance
    axis), the speed there and the earliest time there after leaving the stop before; all
    inf in ``t_s`` from where the bus cannot climb on."""

    s_m: np.ndarray
    v_mps: np.ndarray
    t_s: np.ndarray

    @property
    def time_s(self) -> float:
        """The interval's minimum driving time (inf if the bus cannot climb it)."""
        return float(self.t_s[-1])


@njit(cache=True, nogil=True)
def _forward(z_cap, h, road_n, m_eff, drag, f_max, p_max):
    """Full traction under ``z_cap`` on points ``h`` apart: (z = v^2, the time of each step),
    z = -1 from the first point the bus cannot reach. Below the speed ``p_max / f_max`` the
    force is ``f_max`` and z is smooth in s (Heun's method on dz/ds = 2 (F - road - D z) / m);
    above it the power is ``p_max`` and u = v^3 is (du/ds = 3 (P - (road + D v^2) v) / m,
    no singularity at low speed); a step that crosses is split where it does."""
    n = z_cap.size
    z = np.empty(n)
    dt = np.empty(n - 1)
    z[0] = 0.0
    v_c = p_max / f_max
    for i in range(n - 1):
        z0, r0, r1 = z[i], road_n[i], road_n[i + 1]
        v0 = math.sqrt(z0)
        u0 = v0 * z0
        rest, r_at = h, r0  # what is left of the step in the power regime, and the road force where it starts
        t_torque = 0.0
        if v0 < v_c:  # torque regime: constant acceleration, exact time 2 ds / (v0 + v1)
            k1 = 2.0 * (f_max - r0 - drag * z0) / m_eff
            k2 = 2.0 * (f_max - r1 - drag * (z0 + h * k1)) / m_eff
            z1 = z0 + 0.5 * h * (k1 + k2)
            rest = 0.0
            if z1 > v_c * v_c:  # into the power regime inside the step
                theta = (v_c * v_c - z0) / (z1 - z0)
                t_torque = 2.0 * theta * h / (v0 + v_c)
                rest, r_at, u0, z0 = (1.0 - theta) * h, r0 + theta * (r1 - r0), v_c * v_c * v_c, v_c * v_c
        if rest > 0.0:
            va = u0 ** (1.0 / 3.0)
            k1 = 3.0 * (p_max - (r_at + drag * va * va) * va) / m_eff
            vp = max(u0 + rest * k1, 0.0) ** (1.0 / 3.0)
            k2 = 3.0 * (p_max - (r1 + drag * vp * vp) * vp) / m_eff
            z1 = max(u0 + 0.5 * rest * (k1 + k2), 0.0) ** (2.0 / 3.0)
        capped = z1 > z_cap[i + 1]
        z1 = min(z1, z_cap[i + 1])
        if z1 <= 0.0 and i + 1 < n - 1:  # stalled short of the stop: it cannot climb on
            z[i + 1:] = -1.0
            dt[i:] = np.inf
            return z, dt
        z1 = max(z1, 0.0)
        z[i + 1] = z1
        v1 = math.sqrt(z1)
        u1 = v1 * z1
        if rest > 0.0 and not capped and abs(u1 - u0) > 1e-9 * u1:
            dt[i] = t_torque + 1.5 * rest * (z1 - z0) / (u1 - u0)  # u linear in s: exact in the power regime
        else:
            dt[i] = 2.0 * h / (math.sqrt(z[i]) + v1)  # constant acceleration (or braking, or a cap)
    return z, dt


def _speed_limit_at(route: Route, s: np.ndarray) -> np.ndarray:
    """The route's speed limit at each point, the lower one where it steps there."""
    pos, lim = route.speed_limit_positions_m, route.speed_limit_mps
    right = lim[np.clip(np.searchsorted(pos, s, side="right") - 1, 0, None)]
    left = lim[np.clip(np.searchsorted(pos, s, side="left") - 1, 0, None)]
    return np.minimum(left, right)


def fastest_on_road(route: Route, vehicle: Vehicle, interval: int, step_m: float = ROAD_STEP_M) -> RoadProfile:
    """The fastest drive of interval ``interval`` (0-based) from standstill to standstill."""
    veh = vehicle
    a, b = route.stop_positions_m[interval], route.stop_positions_m[interval + 1]
    n = max(2, int(math.ceil((b - a) / step_m)))
    s = np.linspace(a, b, n + 1)
    h = (b - a) / n
    payload = float(route.payload_kg[interval])
    alpha = np.arctan(route.grade_at(s) / 100.0)
    road = (veh.mass_kg + payload) * veh.gravity_mps2 * (veh.rolling_resistance * np.cos(alpha) + np.sin(alpha))
    drag = 0.5 * veh.air_density_kgm3 * veh.drag_coefficient * veh.frontal_area_m2
    z_cap = _speed_limit_at(route, s) ** 2
    z_cap[0] = z_cap[-1] = 0.0
    if np.isfinite(veh.decel_max_mps2):  # braking into every later cap at the service limit
        ahead = z_cap + 2.0 * veh.decel_max_mps2 * s
        z_cap = np.minimum.accumulate(ahead[::-1])[::-1] - 2.0 * veh.decel_max_mps2 * s
    z, dt = _forward(z_cap, h, road, veh.effective_mass_kg + payload, drag, veh.em_force_max_n, veh.wheel_power_max_w)
    v = np.sqrt(np.maximum(z, 0.0))
    t = np.concatenate([[0.0], np.cumsum(dt)])
    t[z < 0] = np.inf
    return RoadProfile(s_m=s, v_mps=v, t_s=t)


def road_minimum_times_s(route: Route, vehicle: Vehicle, intervals=None, step_m: float = ROAD_STEP_M) -> np.ndarray:
    """The road's minimum driving time of each interval (``intervals``: only those, the
    others NaN); inf where the bus cannot climb it."""
    out = np.full(route.n_intervals, np.nan)
    for j in range(route.n_intervals) if intervals is None else intervals:
        out[int(j)] = fastest_on_road(route, vehicle, int(j), step_m).time_s
    return out


def earliest_passing_s(route: Route, vehicle: Vehicle, position_m: float, step_m: float = ROAD_STEP_M) -> float:
    """The earliest the bus can pass ``position_m`` after leaving the stop before it (it
    must still be able to stop at the next one): the fastest drive's time there."""
    stops = route.stop_positions_m
    j = int(np.clip(np.searchsorted(stops, position_m, side="right") - 1, 0, route.n_intervals - 1))
    prof = fastest_on_road(route, vehicle, j, step_m)
    return float(np.interp(position_m, prof.s_m, prof.t_s))
