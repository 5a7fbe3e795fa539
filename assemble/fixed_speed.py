"""The power split for a speed profile that is fixed: exact, no approximation.

With v known at every node, the limits P/v, the battery loss and the generator's quadratic
are evaluated exactly (at the faster node of each segment for pointwise limits, at the
distance-mean speed for the fuel integral), and the auxiliary load is a known power over a
known time. This is the classical backward approach with an optimised power split, and the
exact re-solve of the SCP optimum.
"""

from __future__ import annotations

import numpy as np

from ..model import Grid, Vehicle
from ..model.physics import (
    distance_mean_speed, em_force_bounds_n, segment_times_s, source_force_max_n, traction_force_n,
)
from ..model.units import KJ, KN

from . import powertrains
from .csc import Triplets
from .energy_offset import offset_battery_energy
from .layout import FixedSpeedLayout
from .power_split import (
    battery_rows, battery_window_rows, demand_rows, loss_coefficient, loss_cone_rows, start_charge_row,
)
from .problem import ConicProblem, diagonal_p
from .scp_problem import objective_terms, sources_rows
from .stops import stop_energy


# A wheel force within this fraction of the EM's rating is the SCP's coasting (F_M = 0 at the
# kink of the EM's electric demand) read back through node speeds: 1e-9..2e-7 kN measured on
# the built-in line. ``coasting=True`` makes it 0, so that the demand's two rows and the force
# balance agree at F_M = 0 (a polish's equations are otherwise inconsistent by that much).
COASTING_FRACTION = 1e-7


def build_fixed_speed_problem(grid: Grid, vehicle: Vehicle, v: np.ndarray, coasting: bool = False) -> ConicProblem:
    """Power-split problem along node speeds ``v`` (m/s). Columns: E, F_M, y, the sources'
    (F_G), F_B. ``coasting``: wheel forces below ``COASTING_FRACTION`` of the EM's rating
    are 0."""
    n = grid.n_segments
    k = np.arange(n)
    dt = segment_times_s(grid, v)
    sources = powertrains.of(vehicle)  # the powertrain's block: its battery end and sources
    energy = stop_energy(grid, vehicle, sources.sources, dt)  # the waits are known here
    lay = FixedSpeedLayout.of(grid.ds_m, energy, sources)
    v_fast = np.maximum(v[:-1], v[1:])
    f_t = traction_force_n(vehicle, grid, v * v)
    lo, hi = em_force_bounds_n(vehicle, grid, v)
    lay.traction_n, lay.em_min_n, lay.em_max_n = f_t, lo, hi
    t = Triplets(lay.n)
    rows = lay.blocks
    ctx = powertrains.Context(t, vehicle, grid, lay, v_mps=v, dt_s=dt)
    energy.bind(ctx)
    rows["battery"] = slice(0, n)
    battery_rows(t, grid, lay, energy)
    start_charge_row(t, vehicle, lay)
    sources_rows(ctx, "zero_rows", "sources_zero")
    n_zero = t.n_rows
    rows["force_balance"] = slice(t.n_rows, t.n_rows + n)
    # where F_t exceeds hi or what the sources feed by round-off only (the caller rejects
    # real excess), F_M is that limit and the verification reports the (tiny) missing brake force
    f_min = np.minimum(np.minimum(np.maximum(f_t, lo), hi), source_force_max_n(vehicle, grid, v))
    if coasting:
        f_min = np.where(np.abs(f_min) < COASTING_FRACTION * vehicle.em_force_max_n, 0.0, f_min)
    r = t.rows(-f_min / KN)
    t.add(r + k, lay.FM, -1.0)
    rows["em_limit"] = slice(t.n_rows, t.n_rows + n)
    r = t.rows(hi / KN)
    t.add(r + k, lay.FM, 1.0)
    first = t.n_rows
    demand_rows(t, vehicle, grid, lay)
    battery_window_rows(t, vehicle, grid, lay, energy)
    rows["demand"] = slice(first, t.n_rows)
    sources_rows(ctx, "store_rows", "sources_store")
    first = t.n_rows
    limits = [*(lim for s in lay.sources for lim in s.limits(vehicle, lay.own)),
              (lay.FB, 1.0, vehicle.battery_power_max_w), (lay.FB, -1.0, -vehicle.battery_power_min_w)]
    for column, sign, power_w in limits:
        r = t.rows(power_w / v_fast / KN)
        t.add(r + k, column, sign)
    rows["power_limits"] = slice(first, t.n_rows)
    n_nonneg = t.n_rows - n_zero
    rows["loss_cone"] = slice(t.n_rows, t.n_rows + 3 * n)
    aux_kn = vehicle.auxiliary_power_w * dt / grid.ds_m / KN if vehicle.auxiliary_power_w else None
    loss_cone_rows(t, grid, lay, -2.0 * np.sqrt(loss_coefficient(vehicle) * v_fast), aux_const_kn=aux_kn)
    sources_rows(ctx, "cone_rows", "sources_cone")
    n_soc = (t.n_rows - n_zero - n_nonneg) // 3
    A, b, _ = t.build()
    lay.m = A.shape[0]
    q = np.zeros(lay.n)
    quad_cols, quad, constant = objective_terms(ctx, q)
    vbar = distance_mean_speed(v)
    P, _ = diagonal_p(lay.n, quad_cols, quad * np.tile(vbar, quad_cols.size // max(n, 1)))
    w = lay.powertrain.battery_value(vehicle)
    if w:
        q[lay.E[-1]] -= w
        constant += w * (vehicle.battery_start_j / 1e3 + energy.per_stop_kj[-1])
    problem = ConicProblem(P=P, q=q, A=A, b=b, n_zero=n_zero, n_nonneg=n_nonneg, n_soc=n_soc,
                           layout=lay, constant_kj=constant, update=None)
    offset_battery_energy(problem, vehicle)  # E - E_ref, window rows scaled: units independent of the pack
    return problem


def warm_point(problem: ConicProblem, vehicle: Vehicle, f_m_n, f_g_n, f_b_n, battery_start_j: float) -> np.ndarray:
    """A point of the fixed-speed problem from a power split (N per segment, J): the forces
    in their columns, y the EM's electric demand ``max(eta F_M, F_M / eta)``, the battery
    energy integrated from its start; the columns of other sources 0 (a polish from here
    finds them)."""
    lay = problem.layout
    x = np.zeros(problem.n)
    f_m = np.asarray(f_m_n, float) / KN
    x[lay.FM] = f_m
    x[lay.Y] = np.maximum(vehicle.em_efficiency * f_m, f_m / vehicle.em_efficiency)
    if lay.FG is not None:
        x[lay.FG] = np.asarray(f_g_n, float) / KN
    f_b = np.asarray(f_b_n, float) / KN
    x[lay.FB] = f_b
    e = battery_start_j / KJ - np.concatenate([[0.0], np.cumsum(lay.ds_m * f_b + lay.drain_kj)])
    x[lay.E] = e[:lay.E.size] - lay.e_offset_kj
    return x
