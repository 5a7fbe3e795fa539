"""Solving: independent formulation, in-place update, the built-in line's claims."""

import json

import numpy as np
import pytest
from conftest import TOL, rel

import socp
from socp.assemble import build_scp_problem
from socp.model import Vehicle, make_grid, route_from_mapping
from socp.core.conic import ConicSolver
from socp.errors import ScheduleError
from socp.core.reference import initial_reference, minimum_time_profile
from socp.core.scp import ScpSolver

pytest.importorskip("cvxpy")
cvxpy_model = pytest.importorskip("peer_cvxpy")


def test_same_optimum_as_independent_cvxpy_formulation(short_grid, vehicle):
    v_ref = initial_reference(short_grid, vehicle)
    ours = ConicSolver(build_scp_problem(short_grid, vehicle, v_ref)).solve()
    assert ours.solved
    theirs, v_cvx = cvxpy_model.solve(short_grid, vehicle, v_ref)
    assert rel(ours.objective, theirs) < TOL["fuel_vs_cvxpy"]


def test_same_scp_result_as_cvxpy_loop(short_route, short_grid, vehicle):
    result = socp.solve(short_route, vehicle, ds=10.0)
    assert result.ok
    obj, v, its, _ = cvxpy_model.scp(short_grid, vehicle, initial_reference(short_grid, vehicle))
    assert rel(result.history[-1].objective_mj * 1e3, obj) < TOL["fuel_vs_cvxpy"]
    assert np.max(np.abs(v - result.speed_mps)) < 0.05  # same profile (m/s)


def test_update_then_solve_equals_fresh_solve(short_grid):
    vehicle = Vehicle(egu_power_max_w=70e3)  # tangent rows bind: a stale value would show
    v0 = initial_reference(short_grid, vehicle)
    solver = ScpSolver(short_grid, vehicle, v_ref=v0)
    _, v1 = solver.solve_convex()
    solver.set_reference(v1)
    updated, _ = solver.solve_convex()
    fresh = ConicSolver(build_scp_problem(short_grid, vehicle, v1)).solve()
    assert updated.solved and fresh.solved
    assert rel(updated.objective, fresh.objective) < TOL["update_vs_fresh"]
    # the speed profile is the same; other variables may be degenerate (e.g. E_B offset)
    z = solver.layout.z
    assert np.allclose(updated.x[z], fresh.x[z], rtol=1e-5, atol=1e-6)


def test_builtin_line_claims(builtin_result):
    r = builtin_result
    s = r.summary()
    assert r.converged and r.iterations <= 6
    assert r.verified and all(c["ok"] for c in s["verification"])
    g = r.grid
    assert np.all(r.speed_mps <= g.v_max_mps + 1e-6)
    assert np.all(np.array(s["interval_times_s"]) <= g.budget_s + 1e-6)
    ref = s["reference"]
    assert ref["drivable"] and ref["verified"]
    assert s["braking_energy_kwh"] < ref["braking_energy_kwh"]
    assert s["max_speed_kmh"] < ref["max_speed_kmh"]
    assert s["fuel_mj"] < ref["fuel_mj"]
    # the convex model's fuel at convergence matches the exact re-evaluation
    assert rel(r.history[-1].objective_mj, s["fuel_mj"]) < 1e-3
    json.dumps(s)  # serialisable


def test_builtin_budgets_are_achievable():
    route = socp.builtin_route()
    _, t_min = minimum_time_profile(make_grid(route, 10.0), Vehicle())
    assert np.all(route.budget_s >= t_min)


def test_budget_below_minimum_time_names_the_interval(short_route):
    tight = short_route.with_budgets([80.0, 30.0])
    with pytest.raises(socp.ScheduleError, match=r"interval 2 \(640 m -> 1400 m\): budget 30.00 s, the minimum achievable time is \d+\.\d\d s") as exc:
        socp.solve(tight, ds=10.0)
    info = exc.value.intervals
    assert [d["interval"] for d in info] == [1] and info[0]["min_time_s"] > 30


def test_grade_too_steep_is_reported():
    r = route_from_mapping({
        "stops": [{"position_m": 0.0}, {"position_m": 500.0, "max_time_s": 200.0}],
        "speed_limit": {"position_m": [0.0], "kmh": [50.0]},
        "grade": {"position_m": [0.0], "percent": [25.0]},
    })
    with pytest.raises(socp.ScheduleError, match="cannot climb"):
        socp.solve(r, ds=10.0)


def test_verification_rejects_a_violated_profile(short_grid, vehicle, short_route):
    """The check can fail: a profile above the speed limit and an EGU power beyond its rating."""
    from socp.core.verify import verify

    result = socp.solve(short_route, vehicle, ds=10.0)
    ev = result.optimum
    ok = verify(short_grid, vehicle, ev.v_mps, ev.f_m_n, ev.f_g_n, ev.f_b_n, ev.battery_j[0])
    assert ok.ok
    too_much = ev.f_g_n * 1.0
    too_much[10] = 1.5 * vehicle.egu_power_max_w / max(ev.v_mps[10], ev.v_mps[11])
    bad = verify(short_grid, vehicle, ev.v_mps, ev.f_m_n, too_much, ev.f_b_n, ev.battery_j[0])
    names = [c.name for c in bad.failed()]
    assert "EGU power max" in names and not bad.ok
    fast = ev.v_mps * 1.0
    fast[~short_grid.is_stop] += 2.0
    bad = verify(short_grid, vehicle, fast, ev.f_m_n, ev.f_g_n, ev.f_b_n, ev.battery_j[0])
    assert "speed limit" in [c.name for c in bad.failed()]


def test_not_converged_is_labelled(short_route):
    r = socp.solve(short_route, ds=10.0, max_iterations=1)
    assert not r.converged and not r.ok and r.status == "not converged" and r.iterations == 1


def test_user_reference_is_used(short_route, short_grid, vehicle):
    v = initial_reference(short_grid, vehicle) * 0.97
    r = socp.solve(short_route, vehicle, ds=10.0, v_ref=v)
    assert np.allclose(r.reference.v_mps, v)
    assert r.ok
    with pytest.raises(ValueError, match="one value per node"):
        socp.solve(short_route, vehicle, ds=10.0, v_ref=v[:-1])


def test_time_cycle_reproduces_distance_and_stops(builtin_result):
    r = builtin_result
    t, v = socp.time_cycle(r.grid, r.speed_mps)
    assert np.allclose(np.diff(t), 1.0)
    dist = np.trapezoid(v, t)
    assert rel(dist, r.grid.length_m) < 2e-3
    assert v[0] == 0 and v[-1] == 0


def test_set_vehicle_reuses_solver_and_equals_fresh_solve(short_route, short_grid):
    small = Vehicle(battery_energy_max_j=0.8 * 3.6e6, egu_power_max_w=150e3, mass_kg=14000.0)
    solver = ScpSolver(short_grid, Vehicle())
    first = solver.run()
    inner = solver.solver._inner._solver
    solver.set_vehicle(small)
    reused = solver.run()
    assert solver.solver._inner._solver is inner  # the same Clarabel object, updated in place
    fresh = socp.solve(short_route, small, ds=10.0)
    assert reused.ok and fresh.ok
    assert rel(reused.summary()["fuel_mj"], fresh.summary()["fuel_mj"]) < TOL["update_vs_fresh"]
    assert rel(reused.summary()["fuel_mj"], first.summary()["fuel_mj"]) > 1e-3  # it did change


def test_continuation_same_optimum_and_falls_back(short_route, monkeypatch):
    """Continuation (coarse grid first) reaches the same fine-grid optimum, also where the
    coarse grid cannot meet a budget the fine grid meets (the coarse level, only a
    reference, gets that budget relaxed); if a coarse level fails all the same, the fine
    grid is solved directly."""
    import socp.core.continuation as api

    fine = 2.0
    direct = socp.solve(short_route, ds=fine, continuation=False)
    old = api.CONTINUATION_MIN_NODES
    try:
        api.CONTINUATION_MIN_NODES = 200  # the short line at 2 m has 701 nodes
        cont = socp.solve(short_route, ds=fine)
        assert cont.coarse is not None and cont.summary()["continuation"]
        assert cont.ok and direct.ok
        assert rel(cont.summary()["fuel_mj"], direct.summary()["fuel_mj"]) < TOL["scp_from_another_start"]
        # a budget the 8 m grid cannot meet but the 2 m grid can
        g2 = make_grid(short_route, fine)
        _, t2 = minimum_time_profile(g2, Vehicle())
        _, t8 = minimum_time_profile(make_grid(short_route, 4 * fine), Vehicle())
        assert t8[0] > t2[0]
        tight = short_route.with_budgets([0.5 * (t2[0] + t8[0]), short_route.budget_s[1]])
        res = socp.solve(tight, ds=fine)
        tight_direct = socp.solve(tight, ds=fine, continuation=False)
        assert res.ok and res.coarse is not None and not res.notes
        assert res.coarse.grid.budget_s[0] > tight.budget_s[0]  # relaxed on the coarse level only
        assert rel(res.summary()["fuel_mj"], tight_direct.summary()["fuel_mj"]) < TOL["scp_from_another_start"]
        assert res.summary()["interval_times_s"][0] <= tight.budget_s[0] * (1 + 1e-6)

        def failing(*args):
            raise ScheduleError("coarse level failed", [])

        monkeypatch.setattr(api, "_relaxed", failing)  # every coarse grid is relaxed
        res = socp.solve(tight, ds=fine)
        assert res.ok and res.coarse is None and any("continuation skipped" in n for n in res.notes)
    finally:
        api.CONTINUATION_MIN_NODES = old


def test_reference_evaluated_on_first_use_and_release(short_grid):
    """The reference column is driven only when read (a sizing loop does not pay for it) and
    equals an eager exact re-drive; a released solver refuses to run again."""
    from socp.core.evaluate import evaluate_profile

    solver = ScpSolver(short_grid, Vehicle())
    res = solver.run(release=True)
    assert res.ok and res._reference is None
    assert "reference" not in res.summary(reference=False) and res._reference is None  # sweeps
    eager = evaluate_profile(short_grid, Vehicle(), solver.v_table)
    assert res.reference.drivable and res._reference is not None
    assert rel(res.reference.verification.fuel_j, eager.verification.fuel_j) < 1e-9
    assert res.summary()["reference"]["fuel_mj"] == pytest.approx(eager.verification.fuel_j / 1e6, rel=1e-9)
    with pytest.raises(RuntimeError, match="released"):
        solver.run()
    with pytest.raises(RuntimeError, match="released"):
        solver.set_reference(res.speed_mps)
