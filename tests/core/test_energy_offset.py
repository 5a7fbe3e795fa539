"""A battery's size does not change the numerics (issue 25, item 5): the battery energy
columns hold E - E_ref and the window rows are scaled (assemble/energy_offset.py).

Before: the built-in line with a battery-electric bus and 12 kW auxiliaries at ds 20 took
4 SCP iterations of 33-36 interior-point iterations at 300 kWh, 10 of 35-53 at 1000 kWh,
11 of 36-61 at 3000 kWh, and its energy used moved by 7e-6 relative with the pack size.
"""

import numpy as np
import pytest
from conftest import DATA, TOL

import socp
from socp.assemble import build_fixed_speed_problem, build_scp_problem, energy_offset, relinearise
from socp.core.reference import initial_reference
from socp.model import make_grid
from socp.model.units import KJ, KWH_J


def _bev(kwh, **extra):
    return socp.vehicle(powertrain="battery-electric", battery_energy_max_kwh=kwh, battery_energy_start_kwh=kwh,
                        auxiliary_power_kw=12.0, **extra)


@pytest.fixture(scope="module")
def line20():
    return make_grid(socp.builtin_route(), 20.0)


@pytest.fixture(scope="module")
def by_size(line20):
    return {k: socp.ScpSolver(line20, _bev(k)).run() for k in (300.0, 3000.0)}


def test_a_big_pack_converges_like_a_small_one(by_size):
    for k, res in by_size.items():
        assert res.ok, (k, res.status)
        assert res.iterations <= 5, (k, res.iterations)
        assert max(it.ipm_iterations for it in res.history) <= 35, (k, [it.ipm_iterations for it in res.history])
    used = [res.summary()["battery_energy_used_kwh"] for res in by_size.values()]
    assert abs(used[0] - used[1]) < 1e-6 * used[0]  # the same optimum (the window never binds below)


def test_the_solution_reads_absolute_energies(by_size):
    res = by_size[3000.0]
    assert res.optimum.battery_j[0] == pytest.approx(3000.0 * KWH_J, rel=TOL["round_off"])


def _absolute(monkeypatch, build):
    """The same problem in absolute kJ (the offset and scaling off)."""
    with monkeypatch.context() as m:
        m.setattr(energy_offset, "SMALL_PACK_KJ", np.inf)
        return build()


@pytest.mark.parametrize("vehicle", [_bev(1000.0), socp.vehicle(powertrain="fuel-cell", battery_energy_max_kwh=24.0,
                                                                  battery_energy_min_kwh=6.0),
                                     socp.vehicle(powertrain="plug-in-series", battery_energy_max_kwh=200.0)])
def test_the_offset_problem_is_the_same_problem(monkeypatch, line20, vehicle):
    v = initial_reference(line20, vehicle)
    for build in (lambda: build_scp_problem(line20, vehicle, v), lambda: build_fixed_speed_problem(line20, vehicle, v)):
        off, ab = build(), _absolute(monkeypatch, build)
        lay = off.layout
        assert lay.e_offset_kj != 0 and ab.layout.e_offset_kj == 0
        assert lay.window_scale < 1 and lay.window_rows.size > 0
        rng = np.random.default_rng(0)
        x = rng.standard_normal(off.n)
        x[lay.E] = vehicle.battery_energy_min_j / KJ + rng.random(lay.E.size) * (
            vehicle.battery_energy_max_j - vehicle.battery_energy_min_j) / KJ  # absolute kJ
        x_off = x.copy()
        x_off[lay.E] -= lay.e_offset_kj
        scale = np.ones(off.m)
        scale[lay.window_rows] = lay.window_scale
        slack_ab, slack_off = ab.b - ab.A @ x, off.b - off.A @ x_off
        assert np.allclose(slack_off, scale * slack_ab, rtol=TOL["round_off"], atol=1e-9 * np.abs(ab.b).max())
        obj = lambda p, y: 0.5 * y @ (p.P @ y) + p.q @ y + p.constant_kj  # noqa: E731
        assert obj(off, x_off) == pytest.approx(obj(ab, x), rel=TOL["round_off"])
        assert lay.battery_start_j(x_off) == pytest.approx(ab.layout.battery_start_j(x), rel=1e-14)
        if off.update is not None:  # the window rows are exactly the battery window block
            assert np.array_equal(lay.window_rows, np.arange(off.m)[lay.block("battery_window")])


def test_the_paper_hybrid_keeps_absolute_units(short_grid, vehicle):
    # its figures are pinned (tests/golden.py) and its braking energy is nearly degenerate
    prob = build_scp_problem(short_grid, vehicle, initial_reference(short_grid, vehicle))
    assert prob.layout.e_offset_kj == 0.0 and prob.layout.window_scale == 1.0


def test_updates_in_place_equal_a_fresh_assembly_for_a_big_pack(line20):
    veh = _bev(1000.0)
    v0 = initial_reference(line20, veh)
    v1 = v0 * (1.0 + 0.1 * np.sin(np.arange(v0.size)))
    moved = build_scp_problem(line20, veh, v0)
    relinearise(moved, v1)
    fresh = build_scp_problem(line20, veh, v1)
    for name in ("b", "q"):
        assert np.allclose(getattr(moved, name), getattr(fresh, name), rtol=TOL["update_vs_fresh"], atol=0)
    assert np.allclose(moved.A.data, fresh.A.data, rtol=TOL["update_vs_fresh"], atol=0)
    assert moved.constant_kj == fresh.constant_kj


def test_a_primal_dual_point_moves_between_pack_sizes(line20):
    a, b = _bev(1000.0), _bev(1000.0).replace(battery_scale=1.1)
    v = initial_reference(line20, a)
    pa, pb = build_scp_problem(line20, a, v), build_scp_problem(line20, b, v)
    x = np.random.default_rng(1).standard_normal(pa.n)
    z = np.random.default_rng(2).random(pa.m)
    xb, zb = energy_offset.move_point(x, z, pa, pb)
    assert np.allclose(pa.layout.battery_on_arrival_j(x), pb.layout.battery_on_arrival_j(xb), rtol=1e-14)
    # the window rows' multipliers times their (scaled) rows are the same unscaled terms
    rows = pa.layout.window_rows
    assert np.allclose(z[rows] * pa.layout.window_scale, zb[rows] * pb.layout.window_scale, rtol=1e-14)


def test_sensitivities_of_a_big_pack_do_not_depend_on_the_units(monkeypatch):
    # the duals of the window rows are scaled and the energies offset; the fixed point's
    # derivative is read in consistent units (core/sensitivity.py), so the figures are those
    # of the absolute problem
    route = socp.load_route(DATA / "short_line.toml")
    veh = _bev(600.0, battery_energy_min_kwh=20.0).replace(battery_energy_start_j=540.0 * KWH_J)
    off = socp.solve(route, veh)
    ab = _absolute(monkeypatch, lambda: socp.solve(route, veh))
    sa = _absolute(monkeypatch, lambda: ab.sensitivities)  # read from its own (absolute) problem
    assert off.ok and ab.ok
    so = off.sensitivities
    assert np.allclose(so.per_budget_s, sa.per_budget_s, rtol=1e-3)
    for key in ("per_battery_scale", "per_mass_kg"):
        assert getattr(so, key) == pytest.approx(getattr(sa, key), rel=1e-3), key
    # the window never binds (start below the top): no marginal value, in either units
    assert abs(so.per_battery_energy_max_kwh) < 1e-6 and abs(sa.per_battery_energy_max_kwh) < 1e-6
