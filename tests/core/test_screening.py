"""Row screening: the solver sees only limit rows near binding, and the answer is the same."""

import numpy as np
import pytest
from conftest import TOL, rel

import socp
from socp.assemble import build_scp_problem, relinearise, row_subset
from socp.model import Vehicle, make_grid
from socp.core.reference import initial_reference
from socp.core.scp import ScpSolver
from socp.core.continuation import forces_on, interpolate_speed
from socp.core.screening import ScreenedSolver
from socp.core.start import Start


def test_row_subset_is_the_rows_kept_and_follows_relinearisation(short_grid):
    veh = Vehicle()
    v0 = initial_reference(short_grid, veh)
    full = build_scp_problem(short_grid, veh, v0)
    rng = np.random.default_rng(1)
    keep = ~full.screenable | (rng.random(full.m) < 0.3)
    sub, entries = row_subset(full, keep)
    assert sub.m == keep.sum() and sub.n == full.n
    assert sub.n_nonneg == full.n_nonneg - int((~keep).sum())
    assert (sub.A != full.A[np.flatnonzero(keep)]).nnz == 0
    assert np.array_equal(sub.b, full.b[keep])
    # values rewritten in the full problem reach the reduced one by the gather
    screen = ScreenedSolver(full)
    screen._use(keep)
    relinearise(full, 0.8 * v0 + 1.0)
    screen.reduced.A.data[:] = 0.0  # a stale copy must not survive the push
    screen._changed = screen._carried(full.update.changed_entries())
    screen._inner.problem = screen.reduced
    screen.push()
    assert (screen.reduced.A != full.A[np.flatnonzero(keep)]).nnz == 0
    assert np.array_equal(screen.reduced.b, full.b[keep])
    with pytest.raises(ValueError, match="zero-cone"):
        row_subset(full, np.zeros(full.m, dtype=bool))


def test_screened_scp_same_optimum_with_fewer_rows(builtin_result):
    grid = builtin_result.grid
    plain = ScpSolver(grid, Vehicle(), screen=False).run()
    solver = ScpSolver(grid, Vehicle())
    res = solver.run()
    assert res.ok and plain.ok and res.iterations == plain.iterations
    assert solver.solver.screened and solver.solver.rows < 0.7 * solver.problem.m
    assert solver.solver._inner.problem.m == solver.solver.rows  # Clarabel holds the reduced rows
    assert res.history[-1].rows == solver.solver.rows
    assert rel(res.summary()["fuel_mj"], plain.summary()["fuel_mj"]) < TOL["update_vs_fresh"]
    assert np.max(np.abs(res.speed_mps - plain.speed_mps)) < 1e-3
    # the one-call API screens too, and agrees
    assert rel(builtin_result.summary()["fuel_mj"], plain.summary()["fuel_mj"]) < TOL["update_vs_fresh"]


def test_violated_rows_are_put_back(short_route):
    """A left-out row that binds later (here: another vehicle with a much weaker EGU, pushed into
    the same screened solver) is put back and solved again: the answer is the fresh one."""
    grid = make_grid(short_route, 5.0)
    solver = ScpSolver(grid, Vehicle())
    assert solver.run().ok and solver.solver.screened
    weak = Vehicle(egu_power_max_w=70e3)
    solver.set_vehicle(weak)
    res = solver.run()
    fresh = socp.solve(short_route, weak, ds=5.0)
    assert solver.solver.rebuilds >= 1
    assert res.ok and fresh.ok
    assert rel(res.summary()["fuel_mj"], fresh.summary()["fuel_mj"]) < TOL["update_vs_fresh"]
    # every row of the full problem holds at the reduced problem's final solution
    x = solver.solver._inner._solver.solve().x
    slack = solver.problem.b - solver.problem.A @ np.asarray(x)
    nz, nn = solver.problem.n_zero, solver.problem.n_nonneg
    assert np.min(slack[nz:nz + nn] / np.maximum(np.abs(solver.problem.b[nz:nz + nn]), 1.0)) > -1e-6


def test_coarse_forces_screen_the_first_fine_solve(short_route):
    """Continuation hands the coarse level's forces down: the fine grid's first solve is
    already reduced, and the optimum is that of the unscreened fine problem."""
    coarse = ScpSolver(make_grid(short_route, 8.0), Vehicle()).run(evaluate=False)
    grid = make_grid(short_route, 2.0)
    v0, forces = interpolate_speed(coarse, grid), forces_on(coarse, grid)
    solver = ScpSolver(grid, Vehicle(), start=Start(v0, forces))
    assert solver.solver.screened and solver.solver.rows < solver.problem.m
    res = solver.run()
    plain = ScpSolver(grid, Vehicle(), v_ref=v0, screen=False).run()
    assert res.ok and plain.ok
    assert rel(res.summary()["fuel_mj"], plain.summary()["fuel_mj"]) < TOL["update_vs_fresh"]
    with pytest.raises(ValueError, match="one value per segment"):
        ScpSolver(grid, Vehicle(), start=Start(v0, (forces[0][:-1], forces[1], forces[2])))


def test_partial_update_of_screened_solver_equals_fresh_solver(short_grid):
    """Only the re-linearised entries are pushed into the screened Clarabel solver (a partial
    update); solving then equals a fresh solver on the same rows of a fresh assembly."""
    from socp.core.conic import ConicSolver

    veh = Vehicle(egu_power_max_w=70e3)  # so that tangent rows bind and a stale one would show
    solver = ScpSolver(short_grid, veh)
    first = solver.run()
    assert solver.solver.screened
    v = 0.7 * first.speed_mps + 0.3 * initial_reference(short_grid, veh)
    solver.set_reference(v)
    updated, _ = solver.solve_convex()
    sub, _ = row_subset(build_scp_problem(short_grid, veh, v), solver.solver.keep)
    fresh = ConicSolver(sub).solve()
    assert updated.solved and fresh.solved
    assert rel(updated.objective, fresh.objective) < TOL["update_vs_fresh"]
    z = solver.layout.z
    assert np.allclose(updated.x[z], fresh.x[z], rtol=1e-5, atol=1e-6)
