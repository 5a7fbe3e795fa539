"""Minimum-time profiles: the fastest profile a vehicle can drive on a grid.

The minimum time of an interval uses the vehicle's exact traction limit (EM torque, EM
power, EGU plus the best battery power, less its loss and the auxiliary load's share of
each segment, ``P_aux dt / ds``) and its deceleration limit; it
ignores the battery energy window, so it is a lower bound on what any profile can do
on this grid (``road_time.py`` gives the road's own, independent of the grid).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..assemble.kernels import max_acceleration_pass
from ..model import Grid, Vehicle
from ..model.physics import drag_coefficient_n_per_m2s2, effective_mass_kg, road_deviation_n, road_force_n, segment_times_s


def interval_times_s(grid: Grid, v: np.ndarray) -> np.ndarray:
    """Driving time of each interval along node speeds ``v`` (inf where it cannot move)."""
    dt = segment_times_s(grid, v)
    return grid.interval_sums(np.where(np.isfinite(dt) & (dt >= 0), dt, np.inf))


def traction(grid: Grid, vehicle: Vehicle) -> tuple:
    """What :func:`fastest_z` needs of the grid and vehicle besides the caps (a caller that
    drives many profiles on one grid computes it once)."""
    # the road force the limits see at each node: its own where it lies above the segment
    # mean, else the mean, because the supply side (EGU + battery) pays for the mean force
    # (a node force below the mean does not lower the power drawn on the segment)
    mean = road_force_n(vehicle, grid)
    up_start, up_end, _, _ = road_deviation_n(vehicle, grid)
    # the sources' power at the wheels before the auxiliary load, which takes its share of
    # each segment, P_aux dt / ds, as the power balance counts it (not P_aux at the node)
    eta, aux, pb = vehicle.em_efficiency, vehicle.auxiliary_power_w, vehicle.battery_power_best_w
    p_src = eta * (vehicle.kind.supply_max_w(vehicle) + pb - vehicle.battery_resistance_ohm * pb**2
                   / vehicle.battery_voltage_v**2)
    return (grid.ds_m, mean + np.maximum(up_start, 0.0), mean + np.maximum(up_end, 0.0), grid.is_stop,
            0.5 * effective_mass_kg(vehicle, grid), drag_coefficient_n_per_m2s2(vehicle),
            vehicle.em_force_max_n, vehicle.em_power_max_w, p_src, eta * aux)


def fastest_z(grid: Grid, vehicle: Vehicle, z_cap: np.ndarray, accel_max: float = np.inf,
              limits: tuple | None = None) -> np.ndarray:
    """Max-acceleration kinetic energy profile under ``z_cap``; -1 where it cannot move.
    ``limits``: :func:`traction` of this grid and vehicle, if the caller has it."""
    ds, road_start, road_end, is_stop, mass_half, drag, f_max, p_em, p_src, aux = (
        traction(grid, vehicle) if limits is None else limits)
    return max_acceleration_pass(np.ascontiguousarray(z_cap, dtype=float), ds, road_start, road_end, is_stop,
                                 mass_half, drag, f_max, p_em, p_src, aux, float(accel_max))


def speeds_and_stalled(z: np.ndarray) -> np.ndarray:
    return np.sqrt(np.maximum(z, 0.0)), z < 0


def minimum_time_profile(grid: Grid, vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """(node speeds of the fastest profile, minimum time per interval; inf if impossible)."""
    z = fastest_z(grid, vehicle, decel_cap(grid, vehicle.decel_max_mps2, grid.v_max_mps**2))
    v, stalled = speeds_and_stalled(z)
    times = interval_times_s(grid, v)
    stalled_seg = stalled[1:] | stalled[:-1]
    for j in np.unique(grid.interval[stalled_seg]):
        times[j] = np.inf
    return v, times


def decel_cap(grid: Grid, decel: float, z_max: np.ndarray) -> np.ndarray:
    """Largest z_k from which every later cap z_max_j is reached braking at ``decel``:
    min over j >= k of z_max_j + 2 a (s_j - s_k)."""
    if not np.isfinite(decel):
        return z_max.copy()
    cap = z_max + 2 * decel * grid.s_m
    return np.minimum.accumulate(cap[::-1])[::-1] - 2 * decel * grid.s_m


def fastest_times_s(grid: Grid, vehicle: Vehicle, standing: np.ndarray) -> np.ndarray:
    """Time from the grid's start to every node along the fastest profile that stands at the
    stops and at the nodes ``standing`` too, braking into each at the deceleration limit (inf
    past a node it cannot move off): no profile that stands there is faster at any point."""
    still = grid.is_stop.copy()
    still[standing] = True
    g = dataclasses.replace(grid, is_stop=still)
    cap = grid.v_max_mps ** 2
    cap[still] = 0.0
    z = fastest_z(g, vehicle, decel_cap(g, vehicle.decel_max_mps2, cap))
    v, stalled = speeds_and_stalled(z)
    dt = segment_times_s(g, v)
    dt[stalled[:-1] | stalled[1:] | ~np.isfinite(dt)] = np.inf
    return np.concatenate([[0.0], np.cumsum(dt)])
