"""The SCP loop's first solve from a nearby optimum (``tight_start``) and the exact re-drive's
kept solver (``conic.keeping_solvers``): the stopping rule and the answer are unchanged."""

import numpy as np
from conftest import TOL, rel

from socp.model import Vehicle
from socp.core.conic import keeping_solvers
from socp.core.evaluate import evaluate_profile
from socp.core.scp import ScpSolver


def test_tight_start_from_the_optimum_meets_eq25_after_one_solve(short_grid):
    cold = ScpSolver(short_grid, Vehicle()).run()
    assert cold.ok and cold.history[0].tolerance == "loose"
    again = ScpSolver(short_grid, Vehicle(), v_ref=cold.speed_mps).run(tight_start=True)
    assert again.ok and again.converged and again.iterations == 1
    first = again.history[0]
    assert first.tolerance == "final" and first.delta_mps <= again.eps_mps  # eq. (25) by a tight solve
    assert rel(again.summary(reference=False)["fuel_mj"], cold.summary(reference=False)["fuel_mj"]) < TOL["update_vs_fresh"]


def test_tight_start_far_from_the_optimum_steers_loosely_again(short_grid):
    cold = ScpSolver(short_grid, Vehicle()).run()
    far = ScpSolver(short_grid, Vehicle(), v_ref=0.7 * cold.speed_mps + 1.0).run(tight_start=True)
    assert far.ok and far.history[0].tolerance == "final" and far.history[0].delta_mps > 10 * far.eps_mps
    assert far.history[1].tolerance == "loose"  # back to steering until close
    assert far.history[-1].tolerance == "final" and far.history[-1].delta_mps <= far.eps_mps
    assert rel(far.summary(reference=False)["fuel_mj"],
               cold.summary(reference=False)["fuel_mj"]) < TOL["scp_from_another_start"]


def test_kept_solver_gives_the_fresh_answer(short_grid):
    cold = ScpSolver(short_grid, Vehicle()).run()
    v = cold.speed_mps
    store: dict = {}
    fresh = [evaluate_profile(short_grid, veh, v) for veh in (Vehicle(), Vehicle(battery_energy_max_j=4e6))]
    with keeping_solvers(store):
        kept = [evaluate_profile(short_grid, veh, v) for veh in (Vehicle(), Vehicle(battery_energy_max_j=4e6))]
    assert len(store) == 1
    assert kept[0].clarabel_setup_time_s > 0 and kept[1].clarabel_setup_time_s == 0  # the second reused it
    for a, b in zip(fresh, kept):
        assert a.verified and b.verified
        assert rel(b.verification.fuel_j, a.verification.fuel_j) < TOL["kernel_twin"]
        assert np.allclose(a.f_g_n, b.f_g_n, rtol=0, atol=1e-9 * np.max(np.abs(a.f_g_n)))
    # outside the block nothing is kept
    evaluate_profile(short_grid, Vehicle(), v)
    assert len(store) == 1


def test_replace_pushes_what_differs_and_solves_as_a_fresh_solver(short_grid):
    from socp.assemble import build_scp_problem
    from socp.core import conic
    from socp.core.conic import ConicSolver
    from socp.core.reference import initial_reference

    v = initial_reference(short_grid, Vehicle())
    problems = [build_scp_problem(short_grid, veh, v) for veh in
                (Vehicle(), Vehicle(egu_power_max_w=150e3, battery_energy_max_j=4e6), Vehicle())]
    kept = ConicSolver(problems[0])
    assert kept._held is None  # a solver never moved keeps no copies
    for p in problems:
        kept.replace(p)
        # what Clarabel holds is the problem's values, the objective's times OBJECTIVE_SCALE
        f = conic.OBJECTIVE_SCALE
        assert np.array_equal(kept._held["A"], p.A.data) and np.array_equal(kept._held["b"], p.b)
        assert np.array_equal(kept._held["P"], p.P.data * f) and np.array_equal(kept._held["q"], p.q * f)
        a, b = kept.solve(), ConicSolver(p).solve()
        assert a.solved and rel(a.objective, b.objective) < TOL["kernel_twin"]


def test_screened_replace_refuses_another_pattern(short_grid, short_route):
    from socp.model import make_grid

    solver = ScpSolver(short_grid, Vehicle())
    solver.run()
    other = ScpSolver(make_grid(short_route, 20.0), Vehicle())
    import pytest

    with pytest.raises(ValueError, match="pattern"):
        solver.solver.replace(other.problem)
