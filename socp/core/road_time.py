"""The road's own minimum driving time: a fact about the route and the vehicle, not a grid.

The fastest the bus can drive an interval, integrated on the road itself in fine steps
(``ROAD_STEP_M``): full traction off the stop, the traction limit at the true speed (EM
torque, EM power, what the sources feed the EM less the auxiliary load: the model's
``Vehicle.wheel_power_max_w``), the road force at the route's grade at each point with the
payload on board, drag at the point's speed, the route's speed limit at the point itself (not
a grid segment's lowest), and braking at the service-braking limit into the next stop and
every limit drop. Nothing of the node grid is used. The grid's own minimum
(``core/reference.py``) is conservative against this: it widens node forces and holds each
segment's acceleration constant (up to ~1.5 % slower at ds 5 m). So a budget below the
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
    """Full traction under ``z_cap`` (z = v^2 on points ``h`` apart), Heun's method on
    dz/ds = 2 (F(v) - road - drag z) / m_eff, F(v) = min(f_max, p_max / v). Returns z, and
    -1 from the first point the bus cannot reach."""
    n = z_cap.size
    z = np.empty(n)
    z[0] = 0.0
    for i in range(n - 1):
        z0 = z[i]
        v0 = math.sqrt(z0)
        f0 = f_max if v0 * f_max <= p_max else p_max / v0
        k1 = 2.0 * (f0 - road_n[i] - drag * z0) / m_eff
        zp = max(z0 + h * k1, 0.0)
        vp = math.sqrt(zp)
        f1 = f_max if vp * f_max <= p_max else p_max / vp
        k2 = 2.0 * (f1 - road_n[i + 1] - drag * zp) / m_eff
        z1 = min(z0 + 0.5 * h * (k1 + k2), z_cap[i + 1])
        if z1 <= 0.0 and i + 1 < n - 1:  # stalled short of the stop: it cannot climb on
            z[i + 1:] = -1.0
            return z
        z[i + 1] = max(z1, 0.0)
    return z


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
    z = _forward(z_cap, h, road, veh.effective_mass_kg + payload, drag, veh.em_force_max_n, veh.wheel_power_max_w)
    stalled = z < 0
    v = np.sqrt(np.maximum(z, 0.0))
    with np.errstate(divide="ignore"):
        dt = 2.0 * h / (v[:-1] + v[1:])
    t = np.concatenate([[0.0], np.cumsum(dt)])
    t[stalled] = np.inf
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
