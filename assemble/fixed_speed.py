"""The power split for a speed profile that is fixed: exact, no approximation.

With v known at every node, the limits P/v, the battery loss and the EGU quadratic are
evaluated exactly (at the faster node of each segment for pointwise limits, at the
distance-mean speed for the fuel integral). This is the classical backward approach with
an optimised power split, and the exact re-solve of the SCP optimum.
"""

from __future__ import annotations

import numpy as np

from ..model import Grid, Vehicle
from ..model.physics import distance_mean_speed, drag_coefficient_n_per_m2s2, segment_times_s, traction_force_n

from .csc import Triplets
from .power_split import battery_rows, demand_rows, fuel_coefficients, loss_coefficient, loss_cone_rows
from .problem import KN, ConicProblem, diagonal_p


def em_force_bounds_n(vehicle: Vehicle, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact range of the mean EM wheel force F_M on each segment for node speeds ``v``.

    At end node j the EM force is F_M + D (z_j - z_other) / 2 (the drag varies on the
    segment); the torque and power limits hold there, at the exact omega of the node."""
    z = v * v
    half_drag = 0.5 * drag_coefficient_n_per_m2s2(vehicle) * (z[1:] - z[:-1])  # node k+1 minus mean
    lo, hi = np.full(z.size - 1, -np.inf), np.full(z.size - 1, np.inf)
    for vj, shift in ((v[:-1], -half_drag), (v[1:], half_drag)):
        with np.errstate(divide="ignore"):
            hi = np.minimum(hi, np.minimum(vehicle.em_force_max_n, vehicle.em_power_max_w / vj) - shift)
            lo = np.maximum(lo, np.maximum(vehicle.em_force_min_n, vehicle.em_power_min_w / vj) - shift)
    return lo, hi


def build_fixed_speed_problem(grid: Grid, vehicle: Vehicle, v: np.ndarray) -> ConicProblem:
    """Power-split problem along node speeds ``v`` (m/s). Columns: E, F_M, y, F_G, F_B."""
    n = grid.n_segments
    k = np.arange(n)
    col = {name: i * n + k for i, name in enumerate(("E", "FM", "Y", "FG", "FB"))}
    col["n"] = 5 * n
    v_fast = np.maximum(v[:-1], v[1:])
    f_t = traction_force_n(vehicle, grid, v * v)
    lo, hi = em_force_bounds_n(vehicle, v)
    t = Triplets(col["n"])
    rows = {"battery": (0, n)}
    battery_rows(t, grid, col)
    n_zero = t.n_rows
    rows["force_balance"] = (t.n_rows, n)
    # where F_t exceeds hi by round-off only (the caller rejects real excess), F_M = hi and
    # the verification reports the (tiny) missing brake force
    r = t.rows(-np.minimum(np.maximum(f_t, lo), hi) / KN)
    t.add(r + k, col["FM"], -1.0)
    rows["em_limit"] = (t.n_rows, n)
    r = t.rows(hi / KN)
    t.add(r + k, col["FM"], 1.0)
    rows["demand"] = (t.n_rows, 5 * n)
    demand_rows(t, vehicle, grid, col)
    rows["power_limits"] = (t.n_rows, 3 * n)
    for name, sign, power_w in (
        ("FG", 1.0, vehicle.egu_power_max_w),
        ("FB", 1.0, vehicle.battery_power_max_w),
        ("FB", -1.0, -vehicle.battery_power_min_w),
    ):
        r = t.rows(power_w / v_fast / KN)
        t.add(r + k, col[name], sign)
    n_nonneg = t.n_rows - n_zero
    rows["loss_cone"] = (t.n_rows, 3 * n)
    loss_cone_rows(t, grid, col, -2.0 * np.sqrt(loss_coefficient(vehicle) * v_fast))
    A, b, _ = t.build()
    a0, lin, quad = fuel_coefficients(vehicle, grid)
    q = np.zeros(col["n"])
    q[col["FG"]] = lin
    P, _ = diagonal_p(col["n"], col["FG"], quad * distance_mean_speed(v))
    constant = a0 * float(np.sum(segment_times_s(grid, v)))
    col["f_t_n"] = f_t
    col["em_bounds_n"] = (lo, hi)
    return ConicProblem(P=P, q=q, A=A, b=b, n_zero=n_zero, n_nonneg=n_nonneg, n_soc=n,
                        columns=col, rows=rows, constant_kj=constant)
