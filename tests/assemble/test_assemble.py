"""The assembled matrices against the physics, the update map against fresh assembly."""

import numpy as np
import pytest
from conftest import TOL

from socp.assemble import build_scp_problem, relinearise
from socp.model.units import KJ, KN
from socp.assemble.kernels import update_numba, update_numpy
from socp.model.physics import distance_mean_speed, segment_times_s, traction_force_n
from socp.core.reference import initial_reference


def _block(prob, name):
    rows = prob.layout.block(name)
    return rows.start, rows.stop - rows.start


def _hand_point(grid, vehicle, prob, v):
    """A point built from the physics: v given, F_M = F_t, some battery use, exact times."""
    lay = prob.layout
    n = grid.n_segments
    x = np.zeros(prob.n)
    z = v * v
    x[lay.z] = z[lay.free_nodes]
    x[lay.w] = v[lay.free_nodes]
    f_t = traction_force_n(vehicle, grid, z)
    f_b = 0.3 * f_t - 500.0 * np.cos(np.arange(n))  # arbitrary battery force (N)
    f_b -= np.sum(f_b * grid.ds_m) / grid.length_m  # balanced: E_B(end) = E_B(0)
    e = 2.0e6 - np.concatenate([[0.0], np.cumsum(grid.ds_m * f_b)])
    eta = vehicle.em_efficiency
    y = np.maximum(eta * f_t, f_t / eta)
    x[lay.FM], x[lay.Y] = f_t / KN, y / KN
    x[lay.FG] = np.maximum(y - f_b, 0) / KN
    x[lay.E] = e[:-1] / KJ
    x[lay.dt] = segment_times_s(grid, v)
    return x, f_t, f_b, e


def test_matrices_reproduce_the_physics(short_grid, vehicle):
    g = short_grid
    v = initial_reference(g, vehicle)
    prob = build_scp_problem(g, vehicle, v)
    x, f_t, f_b, e = _hand_point(g, vehicle, prob, v)
    slack = prob.b - prob.A @ x
    tol = TOL["physics_residual"]
    # the battery force is the eliminated difference of battery energies (cyclic)
    lay = prob.layout
    assert np.all(lay.FB < 0) and prob.n_zero == 0
    assert np.allclose(lay.forces_n(x)[2], f_b, rtol=1e-9, atol=1e-6)
    assert lay.battery_start_j(x) == pytest.approx(e[0], rel=1e-12)
    assert np.allclose(lay.speeds_mps(x), v, rtol=1e-12)
    first, count = _block(prob, "force_balance")
    assert np.abs(slack[first:first + count]).max() < tol * 1e3  # F_M - F_t = 0 (kN)
    # with F_M = F_t + 1 kN, the force-balance slack is 1 kN: it is the brake force
    x2 = x.copy()
    x2[lay.FM] += 1.0
    s2 = prob.b - prob.A @ x2
    assert np.allclose(s2[first:first + count], 1.0, atol=1e-9)
    # time cones: exact dt and w = v put every cone on its boundary (4 dt W = 8 ds)
    first, count = _block(prob, "time_cone")
    c = slack[first:first + count].reshape(-1, 3)
    assert np.allclose(c[:, 0] ** 2 - c[:, 1] ** 2, c[:, 2] ** 2, rtol=1e-9)
    assert np.allclose(c[:, 2] ** 2, 8 * g.ds_m)
    # speed cones: w = sqrt(z) on the boundary
    first, count = _block(prob, "speed_cone")
    c = slack[first:first + count].reshape(-1, 3)
    assert np.allclose(c[:, 0] ** 2 - c[:, 1] ** 2 - c[:, 2] ** 2, 0.0, atol=1e-7)
    # at v_ref = v the tangent limits equal the exact limits: the EGU row reads P_Gmax / v
    first, count = _block(prob, "power_limits")
    fg_rows = slice(first + 2 * count // 5, first + 3 * count // 5)
    rhs = prob.b[fg_rows] - (prob.A @ np.where(np.isin(np.arange(prob.n), lay.z), x, 0))[fg_rows]
    node = prob.update.t_node[2 * count // 5: 3 * count // 5]
    assert np.allclose(rhs, vehicle.egu_power_max_w / np.maximum(v[node], 1.0) / KN, rtol=1e-9)
    # battery discharge rows (F_B through the battery energies): slack P_Bmax / v - F_B
    fb_rows = slice(first + 3 * count // 5, first + 4 * count // 5)
    node = prob.update.t_node[3 * count // 5: 4 * count // 5]
    k = np.arange(g.n_segments)  # rows for (segment, node) = (k, k) then (k, k + 1), moving nodes only
    seg = np.concatenate([k, k])[np.isin(np.concatenate([k, k + 1]), lay.free_nodes)]
    expected = vehicle.battery_power_max_w / np.maximum(v[node], 1.0) / KN - f_b[seg] / KN
    assert np.allclose(slack[fb_rows], expected, rtol=1e-9, atol=1e-9)
    # loss cones: (1 + u, -1 + u, 2 sqrt(c v_fast) F_B) with u = F_G + F_B - y
    first, count = _block(prob, "loss_cone")
    c = slack[first:first + count].reshape(-1, 3)
    u = x[lay.FG] + f_b / KN - x[lay.Y]
    assert np.allclose(c[:, 0], 1 + u) and np.allclose(c[:, 1], u - 1)
    coef = KN * vehicle.battery_resistance_ohm / vehicle.battery_voltage_v ** 2
    assert np.allclose(c[:, 2], 2 * np.sqrt(coef * np.maximum(v[:-1], v[1:])) * f_b / KN, rtol=1e-9, atol=1e-12)
    # objective at the point equals the fuel of the exact model when v_ref = v
    fuel_kj = 0.5 * x @ (prob.P @ x) + prob.q @ x
    f_g = x[lay.FG] * KN
    exact = np.sum(vehicle.fuel_a0_w * segment_times_s(g, v) + vehicle.fuel_a1 * f_g * g.ds_m
                   + vehicle.fuel_a2_per_w * f_g**2 * g.ds_m * distance_mean_speed(v))
    assert fuel_kj * KJ == pytest.approx(exact, rel=1e-9)


def test_cone_order_and_sizes(short_grid, vehicle):
    prob = build_scp_problem(short_grid, vehicle, initial_reference(short_grid, vehicle))
    assert prob.n_zero + prob.n_nonneg + 3 * prob.n_soc == prob.m
    assert prob.n_zero == 0 and "battery" not in prob.layout.blocks  # dynamics eliminated with F_B
    assert prob.layout.block("loss_cone").start == prob.n_zero + prob.n_nonneg
    P = prob.P.tocoo()
    assert np.all(P.row <= P.col)  # upper triangular
    assert prob.A.has_sorted_indices


def test_numba_kernel_equals_numpy_twin(short_grid, vehicle):
    prob = build_scp_problem(short_grid, vehicle, initial_reference(short_grid, vehicle))
    rng = np.random.default_rng(7)
    v = rng.uniform(0, 20, short_grid.n_nodes)
    v[short_grid.is_stop] = 0.0
    v[3] = 0.2  # below the floor
    outs = []
    for kernel in (update_numba, update_numpy):
        a, b, p = prob.A.data.copy(), prob.b.copy(), prob.P.data.copy()
        kernel(prob.update, v, a, b, p)
        outs.append((a, b, p))
    for x, y in zip(*outs):
        np.testing.assert_allclose(x, y, rtol=TOL["kernel_twin"], atol=0)
    assert not np.allclose(outs[0][0], prob.A.data)  # it did change something


def test_relinearise_equals_fresh_assembly(short_grid, vehicle):
    v0 = initial_reference(short_grid, vehicle)
    v1 = v0 * 0.9 + 0.5 * ~short_grid.is_stop
    prob = build_scp_problem(short_grid, vehicle, v0)
    relinearise(prob, v1)
    fresh = build_scp_problem(short_grid, vehicle, v1)
    assert (prob.A != fresh.A).nnz == 0 and np.array_equal(prob.b, fresh.b) and (prob.P != fresh.P).nnz == 0
    assert np.array_equal(prob.A.indices, fresh.A.indices) and np.array_equal(prob.A.indptr, fresh.A.indptr)
