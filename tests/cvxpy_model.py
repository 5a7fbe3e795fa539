"""The same discrete problem written once more with a modelling layer (CVXPY).

Independent of ``assemble/``: written from DESIGN.md Sec. 3-4 with CVXPY atoms (the time
term as ``inv_pos(sqrt(z_k) + sqrt(z_k+1))``, the battery loss as a square), in the same
scaled units (kN, kJ). Test and benchmark dependency only.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from model.physics import distance_mean_speed

V_FLOOR = 1.0


def fm_node(z, fm, drag, off):
    """EM force at the start (off=0) or end (off=1) node: the mean plus half the drag change."""
    half = 0.5 * drag * (z[1:] - z[:-1])
    return fm - half if off == 0 else fm + half


def build(grid, vehicle, v_ref):
    veh = vehicle
    n = grid.n_segments
    ds = grid.ds_m
    z = cp.Variable(n + 1, name="z")
    fm, fg, fb = cp.Variable(n, name="fm"), cp.Variable(n, name="fg"), cp.Variable(n, name="fb")
    e = cp.Variable(n + 1, name="e")
    m_half = 0.5 * veh.effective_mass_kg / 1e3
    drag = 0.5 * veh.air_density_kgm3 * veh.drag_coefficient * veh.frontal_area_m2 / 1e3
    alpha = np.arctan(grid.grade_percent / 100)
    road = veh.mass_kg * veh.gravity_mps2 * (veh.rolling_resistance * np.cos(alpha) + np.sin(alpha)) / 1e3
    eta = veh.em_efficiency
    f_t = m_half * (z[1:] - z[:-1]) / ds + drag * 0.5 * (z[:-1] + z[1:]) + road
    vr = np.maximum(v_ref, V_FLOOR)
    v_fast = np.maximum(v_ref[:-1], v_ref[1:])
    loss = 1e3 * veh.battery_resistance_ohm * v_fast / veh.battery_voltage_v**2
    dt = 2 * cp.multiply(ds, cp.inv_pos(cp.sqrt(z[:-1]) + cp.sqrt(z[1:])))
    cons = [
        z[grid.is_stop] == 0, z >= 0,
        fm >= f_t,
        fm_node(z, fm, drag, 0) <= veh.em_force_max_n / 1e3, fm_node(z, fm, drag, 0) >= veh.em_force_min_n / 1e3,
        fm_node(z, fm, drag, 1) <= veh.em_force_max_n / 1e3, fm_node(z, fm, drag, 1) >= veh.em_force_min_n / 1e3,
        fg >= 0,
        fg + fb >= cp.maximum(eta * fm, fm / eta) + cp.multiply(loss, cp.square(fb)),
        e[1:] == e[:-1] - cp.multiply(ds, fb), e[0] == e[-1],
        e <= veh.battery_energy_max_j / 1e3, e >= veh.battery_energy_min_j / 1e3,
    ]
    moving = np.flatnonzero(~grid.is_stop)
    cons += [z[moving] <= grid.v_max_mps[moving] ** 2]
    vmin = moving[grid.v_min_mps[moving] > 0]
    if vmin.size:
        cons += [z[vmin] >= grid.v_min_mps[vmin] ** 2]
    if np.isfinite(veh.decel_max_mps2):
        cons += [z[:-1] - z[1:] <= 2 * veh.decel_max_mps2 * ds]
    for off in (0, 1):  # tangent limits at both end nodes of each segment
        seg = np.flatnonzero(~grid.is_stop[off:n + off])
        j = seg + off
        def tangent(p_w):
            p = p_w / 1e3
            return cp.multiply(p / (2 * vr[j]), 3 - cp.multiply(1 / vr[j] ** 2, z[j]))
        f_node = fm_node(z, fm, drag, off)[seg]
        cons += [
            f_node <= tangent(veh.em_power_max_w), f_node >= -tangent(-veh.em_power_min_w),
            fg[seg] <= tangent(veh.egu_power_max_w),
            fb[seg] <= tangent(veh.battery_power_max_w), fb[seg] >= -tangent(-veh.battery_power_min_w),
        ]
    for jv in range(grid.n_intervals):
        cons.append(cp.sum(dt[grid.interval == jv]) <= grid.budget_s[jv])
    vbar = distance_mean_speed(v_ref)
    fuel = (veh.fuel_a0_w / 1e3 * cp.sum(dt) + veh.fuel_a1 * cp.sum(cp.multiply(ds, fg))
            + veh.fuel_a2_per_w * 1e3 * cp.sum(cp.multiply(ds * vbar, cp.square(fg))))
    return cp.Problem(cp.Minimize(fuel), cons), {"z": z, "fm": fm, "fg": fg, "fb": fb, "e": e}


def solve(grid, vehicle, v_ref):
    """Objective (kJ) and node speeds of the convex problem linearised at ``v_ref``."""
    prob, var = build(grid, vehicle, v_ref)
    prob.solve(solver=cp.CLARABEL)
    assert prob.status == cp.OPTIMAL, prob.status
    # prob.value re-evaluates sqrt(z) and is NaN when z sits at -1e-12; take the solver's value
    return prob.solution.opt_val, np.sqrt(np.maximum(var["z"].value, 0))


def scp(grid, vehicle, v_ref, eps=1e-3, max_iterations=20):
    """The SCP loop through CVXPY (rebuilt every iteration); returns (objective kJ, v, iterations)."""
    w = np.zeros(grid.n_nodes)
    w[:-1] += 0.5 * grid.ds_m
    w[1:] += 0.5 * grid.ds_m
    for it in range(1, max_iterations + 1):
        obj, v = solve(grid, vehicle, v_ref)
        delta = np.sum(np.abs(v - v_ref) * w) / grid.length_m
        v_ref = v
        if delta <= eps:
            break
    return obj, v, it
