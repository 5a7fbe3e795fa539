"""The exact vehicle model of DESIGN.md Sec. 2 on the distance grid, in SI units.

Everything here is evaluated at the *true* speed; it is what the verification, the
minimum-time profile and the fixed-speed (backward) problem are built on.
"""

from __future__ import annotations

import numpy as np

from .grid import Grid
from .vehicle import Vehicle


def road_force_n(vehicle: Vehicle, grid: Grid) -> np.ndarray:
    """Rolling resistance plus grade force on each segment, m g (c_r cos a + sin a)."""
    alpha = np.arctan(grid.grade_percent / 100.0)
    return vehicle.mass_kg * vehicle.gravity_mps2 * (vehicle.rolling_resistance * np.cos(alpha) + np.sin(alpha))


def drag_coefficient_n_per_m2s2(vehicle: Vehicle) -> float:
    """rho_a c_d A_f / 2: drag force per unit v^2."""
    return 0.5 * vehicle.air_density_kgm3 * vehicle.drag_coefficient * vehicle.frontal_area_m2


def traction_force_n(vehicle: Vehicle, grid: Grid, z: np.ndarray) -> np.ndarray:
    """Wheel force F_t needed on each segment for the node kinetic-energy states z = v^2.

    The Euler step of DESIGN.md Sec. 4 with drag at the segment mean of z:
    F_t = (m + I/r^2) (z_k+1 - z_k) / (2 ds) + F_road + D (z_k + z_k+1) / 2.
    """
    dz = np.diff(z)
    return (
        vehicle.effective_mass_kg * dz / (2 * grid.ds_m)
        + road_force_n(vehicle, grid)
        + drag_coefficient_n_per_m2s2(vehicle) * 0.5 * (z[:-1] + z[1:])
    )


def segment_times_s(grid: Grid, v: np.ndarray) -> np.ndarray:
    """Exact travel time of each segment at constant acceleration: 2 ds / (v_k + v_k+1)."""
    with np.errstate(divide="ignore"):
        return 2 * grid.ds_m / (v[:-1] + v[1:])


def distance_mean_speed(v: np.ndarray) -> np.ndarray:
    """Distance-average of v on each segment when v^2 is linear in distance.

    (2/3) (v0^2 + v0 v1 + v1^2) / (v0 + v1); it is what turns a force held constant on the
    segment into the exact integral of a term proportional to v (EGU a2 loss).
    """
    v0, v1 = v[:-1], v[1:]
    total = v0 + v1
    with np.errstate(invalid="ignore", divide="ignore"):
        out = (2.0 / 3.0) * (v0 * v0 + v0 * v1 + v1 * v1) / total
    return np.where(total > 0, out, 0.0)


def em_node_forces_n(vehicle: Vehicle, v: np.ndarray, f_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """EM wheel force at the start and end node of each segment for its mean ``f_m``.

    The drag varies along a segment with z = v^2 (linear in distance), so the force at end
    node j is F_M + D (z_j - z_other) / 2; the EM limits hold there, at each node's omega."""
    half = 0.5 * drag_coefficient_n_per_m2s2(vehicle) * np.diff(np.asarray(v, float) ** 2)
    return f_m - half, f_m + half


def em_force_bounds_n(vehicle: Vehicle, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact range of the mean EM wheel force F_M on each segment for node speeds ``v``:
    the torque and power limits at the exact omega of both end nodes, for the node forces
    of :func:`em_node_forces_n`."""
    v = np.asarray(v, float)
    lo, hi = np.full(v.size - 1, -np.inf), np.full(v.size - 1, np.inf)
    start, end = em_node_forces_n(vehicle, v, np.zeros(v.size - 1))  # node force minus mean
    for vj, shift in ((v[:-1], start), (v[1:], end)):
        with np.errstate(divide="ignore"):
            hi = np.minimum(hi, np.minimum(vehicle.em_force_max_n, vehicle.em_power_max_w / vj) - shift)
            lo = np.maximum(lo, np.maximum(vehicle.em_force_min_n, vehicle.em_power_min_w / vj) - shift)
    return lo, hi


def interval_times_s(grid: Grid, v: np.ndarray) -> np.ndarray:
    """Driving time of each interval along node speeds ``v`` (exact segment times summed)."""
    return grid.interval_sums(segment_times_s(grid, v))
