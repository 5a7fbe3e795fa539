"""The exact vehicle model of docs/method.md (section 2) on the distance grid, in SI units.

Everything here is evaluated at the *true* speed; it is what the verification, the
minimum-time profile and the fixed-speed (backward) problem are built on.
"""

from __future__ import annotations

import numpy as np

from .grid import Grid
from .vehicle import Vehicle


def mass_kg(vehicle: Vehicle, grid: Grid) -> np.ndarray:
    """Mass on each segment: the vehicle and the payload on board there."""
    return vehicle.mass_kg + grid.payload_kg


def effective_mass_kg(vehicle: Vehicle, grid: Grid) -> np.ndarray:
    """Mass plus the rotational inertia seen at the wheels, per segment."""
    return vehicle.effective_mass_kg + grid.payload_kg


def road_force_at_n(vehicle: Vehicle, grade_percent, mass=None) -> np.ndarray:
    """Rolling resistance plus grade force at a grade, m g (c_r cos a + sin a) (``mass``
    default the vehicle's); increasing in the grade (for any grade below 1/c_r)."""
    alpha = np.arctan(np.asarray(grade_percent, dtype=float) / 100.0)
    m = vehicle.mass_kg if mass is None else mass
    return m * vehicle.gravity_mps2 * (vehicle.rolling_resistance * np.cos(alpha) + np.sin(alpha))


def mean_road_force_n(vehicle: Vehicle, grades, mass) -> np.ndarray:
    """Distance mean of the road force over segments whose grade is ``grades`` (a
    ``SegmentGrades``: the exact means of sin and cos of the angle), at ``mass`` on each."""
    return mass * vehicle.gravity_mps2 * (vehicle.rolling_resistance * grades.mean_cos + grades.mean_sin)


def road_force_n(vehicle: Vehicle, grid: Grid) -> np.ndarray:
    """Distance mean of the road force over each segment (exact for the route's grade)."""
    return mean_road_force_n(vehicle, grid.grades, mass_kg(vehicle, grid))


def road_deviation_n(vehicle: Vehicle, grid: Grid) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """How far the road force at each end node may lie above and below the segment mean:
    ``(up_start, up_end, down_start, down_end)`` per segment, N.

    Where the grade is linear on a segment these are the node's own road force minus the
    mean; a grade breakpoint inside the segment widens them to its extreme, so that limits
    written at the two nodes hold at the breakpoint too (the demanded force is then largest
    or smallest there)."""
    g = grid.grades
    m = mass_kg(vehicle, grid)
    mean = road_force_n(vehicle, grid)
    at_node_start = road_force_at_n(vehicle, g.node_percent[:-1], m) - mean
    at_node_end = road_force_at_n(vehicle, g.node_percent[1:], m) - mean
    finite_hi, finite_lo = np.isfinite(g.inner_max_percent), np.isfinite(g.inner_min_percent)
    inner_hi = np.where(finite_hi, road_force_at_n(vehicle, np.where(finite_hi, g.inner_max_percent, 0.0), m) - mean,
                        -np.inf)
    inner_lo = np.where(finite_lo, road_force_at_n(vehicle, np.where(finite_lo, g.inner_min_percent, 0.0), m) - mean,
                        np.inf)
    return (np.maximum(at_node_start, inner_hi), np.maximum(at_node_end, inner_hi),
            np.minimum(at_node_start, inner_lo), np.minimum(at_node_end, inner_lo))


def drag_coefficient_n_per_m2s2(vehicle: Vehicle) -> float:
    """rho_a c_d A_f / 2: drag force per unit v^2."""
    return 0.5 * vehicle.air_density_kgm3 * vehicle.drag_coefficient * vehicle.frontal_area_m2


def traction_force_n(vehicle: Vehicle, grid: Grid, z: np.ndarray) -> np.ndarray:
    """Wheel force F_t needed on each segment for the node kinetic-energy states z = v^2.

    The Euler step of docs/method.md (section 4) with drag at the segment mean of z:
    F_t = (m + I/r^2) (z_k+1 - z_k) / (2 ds) + F_road + D (z_k + z_k+1) / 2.
    """
    dz = np.diff(z)
    return (
        effective_mass_kg(vehicle, grid) * dz / (2 * grid.ds_m)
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


def em_node_forces_n(vehicle: Vehicle, grid: Grid, v: np.ndarray, f_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The largest and smallest EM wheel force at the start and end node of each segment
    for its mean ``f_m``: ``(hi_start, hi_end, lo_start, lo_end)``.

    Brakes take a constant share of a segment, so the EM force follows the demanded force:
    at end node j it is F_M + D (z_j - z_other) / 2 (drag varies with z = v^2, linear in
    distance) plus the road force there less its segment mean (``road_deviation_n``: where a
    grade breakpoint lies inside the segment, the extreme it reaches there). Limits written
    for these hold at every point of the segment."""
    half = 0.5 * drag_coefficient_n_per_m2s2(vehicle) * np.diff(np.asarray(v, float) ** 2)
    up0, up1, down0, down1 = road_deviation_n(vehicle, grid)
    return f_m - half + up0, f_m + half + up1, f_m - half + down0, f_m + half + down1


def em_force_bounds_n(vehicle: Vehicle, grid: Grid, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact range of the mean EM wheel force F_M on each segment for node speeds ``v``:
    the torque and power limits at the exact omega of both end nodes, for the node forces
    of :func:`em_node_forces_n`."""
    v = np.asarray(v, float)
    hi0, hi1, lo0, lo1 = em_node_forces_n(vehicle, grid, v, np.zeros(v.size - 1))  # node force minus mean
    with np.errstate(divide="ignore"):
        hi = np.minimum(np.minimum(vehicle.em_force_max_n, vehicle.em_power_max_w / v[:-1]) - hi0,
                        np.minimum(vehicle.em_force_max_n, vehicle.em_power_max_w / v[1:]) - hi1)
        lo = np.maximum(np.maximum(vehicle.em_force_min_n, vehicle.em_power_min_w / v[:-1]) - lo0,
                        np.maximum(vehicle.em_force_min_n, vehicle.em_power_min_w / v[1:]) - lo1)
    return lo, hi


def source_force_max_n(vehicle: Vehicle, grid: Grid, v: np.ndarray) -> np.ndarray:
    """Largest mean EM wheel force (motoring) the sources can feed on each segment for node
    speeds ``v``: the generator at its limit and the battery at its best discharge power
    ``P_b`` less its loss, both at the faster node (where forces constant on the segment
    reach their largest power and the loss ``R v F_B^2 / V^2`` its largest share), less the
    auxiliary load's share ``P_aux dt / ds``, through the EM's efficiency:
    ``eta ((P_G + P_b - R P_b^2 / V^2) / v_fast - P_aux dt / ds)``. The fixed-speed problem's
    rows allow exactly this much; the drivability check refuses beyond it."""
    v = np.asarray(v, float)
    veh = vehicle
    pb = veh.battery_power_best_w
    electric_w = veh.kind.supply_max_w(veh) + pb - veh.battery_resistance_ohm * pb**2 / veh.battery_voltage_v**2
    v_fast = np.maximum(v[:-1], v[1:])
    with np.errstate(divide="ignore"):
        per_m = np.where(v_fast > 0, electric_w / v_fast, np.inf)
    aux = veh.auxiliary_power_w * segment_times_s(grid, v) / grid.ds_m if veh.auxiliary_power_w else 0.0
    return veh.em_efficiency * (per_m - aux)


def interval_times_s(grid: Grid, v: np.ndarray) -> np.ndarray:
    """Driving time of each interval along node speeds ``v`` (exact segment times summed)."""
    return grid.interval_sums(segment_times_s(grid, v))
