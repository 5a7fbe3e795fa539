"""Rows shared by the SCP problem and the fixed-speed problem: the power split.

Per segment k: EM wheel force F_M, its electric demand y >= max(eta F_M, F_M / eta), EGU
force F_G >= 0, battery force F_B (chemical power over speed); per node: battery energy
E_B, with the last node identified with the first (charge balance E_B(0) = E_B(s_f)).
F_B is a column of its own with the battery dynamics as equalities, or (``lay.FB is None``)
eliminated: F_B,k = (E_B,k - E_B,k+1) / ds, one column and row fewer.
Power balance with battery loss: F_G + F_B - y >= c(v) F_B^2, a rotated cone written as
the 3-d second-order cone (u + 1, u - 1, 2 sqrt(c) F_B), u = F_G + F_B - y.
"""

from __future__ import annotations

import numpy as np

from ..model import Grid, Vehicle
from ..model.units import KJ, KN

from .csc import Triplets


def battery_rows(t: Triplets, grid: Grid, lay) -> None:
    """Zero cone: E_B,k+1 - E_B,k + ds F_B,k = 0 (kJ), cyclic."""
    n = grid.n_segments
    k = np.arange(n)
    r = t.rows(np.zeros(n))
    t.add(r + k, lay.E[(k + 1) % n], 1.0)
    t.add(r + k, lay.E[k], -1.0)
    t.add(r + k, lay.FB[k], grid.ds_m)


def add_battery_force(t: Triplets, rows: np.ndarray, seg: np.ndarray, vals, grid: Grid, lay) -> np.ndarray:
    """Add ``vals * F_B[seg]`` to ``rows``; returns the entry numbers (two per row, E_B,k
    first then E_B,k+1, where F_B is eliminated)."""
    if lay.FB is not None:
        return t.add(rows, lay.FB[seg], vals)
    n = grid.n_segments
    vals = np.broadcast_to(np.asarray(vals, float), np.shape(rows))
    ds = grid.ds_m[seg]
    here = t.add(rows, lay.E[seg], vals / ds)
    there = t.add(rows, lay.E[(seg + 1) % n], -vals / ds)
    return np.concatenate([here, there])


def demand_rows(t: Triplets, vehicle: Vehicle, grid: Grid, lay) -> None:
    """Nonnegative cone: y >= eta F_M, y >= F_M / eta, F_G >= 0, battery window."""
    n = grid.n_segments
    eta = vehicle.em_efficiency
    k = np.arange(n)
    for factor in (eta, 1.0 / eta):
        r = t.rows(np.zeros(n))
        t.add(r + k, lay.FM, factor)
        t.add(r + k, lay.Y, -1.0)
    r = t.rows(np.zeros(n))
    t.add(r + k, lay.FG, -1.0)
    r = t.rows(np.full(n, vehicle.battery_energy_max_j / KJ))
    t.add(r + k, lay.E, 1.0)
    r = t.rows(np.full(n, -vehicle.battery_energy_min_j / KJ))
    t.add(r + k, lay.E, -1.0)


def loss_cone_rows(t: Triplets, grid: Grid, lay, fb_coef: np.ndarray) -> np.ndarray:
    """Second-order cones (u + 1, u - 1, -fb_coef F_B); returns the entry numbers of the
    F_B coefficients (they depend on the speed; see ``add_battery_force``). ``fb_coef`` = -2 sqrt(c)."""
    n = grid.n_segments
    k = np.arange(n)
    r = t.rows(np.tile([1.0, -1.0, 0.0], n)) + 3 * k
    for off in (0, 1):
        t.add(r + off, lay.FG, -1.0)
        add_battery_force(t, r + off, k, -1.0, grid, lay)
        t.add(r + off, lay.Y, 1.0)
    return add_battery_force(t, r + 2, k, fb_coef, grid, lay)


def loss_coefficient(vehicle: Vehicle) -> float:
    """c / v in scaled units: loss force (kN) = c F_B(kN)^2 with c = 1e3 R v / V^2."""
    return KN * vehicle.battery_resistance_ohm / vehicle.battery_voltage_v**2


def fuel_coefficients(vehicle: Vehicle, grid: Grid) -> tuple[float, np.ndarray, np.ndarray]:
    """Fuel (kJ) = a0 dt + a1 ds F_G + 1/2 (2 a2' ds vbar) F_G^2 with F_G in kN.

    Returns (a0 in kW, linear coefficient on F_G per segment, P coefficient per unit vbar).
    """
    a0 = vehicle.fuel_a0_w / 1e3
    lin = vehicle.fuel_a1 * grid.ds_m
    quad = 2.0 * vehicle.fuel_a2_per_w * KN * grid.ds_m
    return a0, lin, quad
