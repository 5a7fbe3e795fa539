"""Solves that only steer keep a solution that violates rows screening left out (issue 28 at
2 m): the first fine solve from a coarser level's start, and every solve of a coarse level.
The rows are back for the next solve; the optimum is the same fixed point, verified exactly."""

import numpy as np
from conftest import TOL, rel

from socp.core.reference import initial_reference
from socp.core.scp import ScpSolver
from socp.core.start import Start
from socp.model import Vehicle, make_grid


def _zero_force_start(grid, vehicle):
    """A start whose forces (all zero) leave out the traction and braking limit rows the
    first solution needs: it cannot but violate them."""
    zero = np.zeros(grid.n_segments)
    return Start(v_ref_mps=initial_reference(grid, vehicle), forces_n=(zero, zero, zero))


def test_first_solve_from_a_start_that_violates_left_out_rows_steers(short_route):
    grid, vehicle = make_grid(short_route, 10.0), Vehicle()
    solver = ScpSolver(grid, vehicle, start=_zero_force_start(grid, vehicle))
    full_rows = solver.problem.m
    first_rows = solver.solver.rows
    assert first_rows < full_rows  # screened at the start's forces
    res = solver.run()
    assert res.ok, res.status
    first = res.history[0]
    assert first.delta_mps > res.eps_mps
    assert any(n.startswith("SCP iteration 1: its solution violates") for n in res.notes), res.notes
    assert first.rows == first_rows  # one solve of the screened rows, not repeated with them back
    assert res.history[1].rows > first_rows  # the violated rows are back for the next solve
    assert all(h.rows > first_rows for h in res.history[1:])
    plain = ScpSolver(grid, vehicle).run()
    assert plain.ok
    # the same fixed point to eps: the exact re-check's fuel, from two starts
    assert rel(res.summary(reference=False)["fuel_mj"], plain.summary(reference=False)["fuel_mj"]) < TOL["scp_from_another_start"]
    assert np.sum(np.abs(res.speed_mps - plain.speed_mps) * grid.node_weights_m) / grid.length_m < 2 * res.eps_mps


def test_a_coarse_level_keeps_a_solution_that_violates_left_out_rows(short_route):
    """Within eps, a fine grid's solve that violates a left-out row is solved again with the
    rows back (eq. (25) is only met by a solution of every row); a coarse level's
    (``relaxed_steers``) is kept, the rows back for its next solve."""
    grid, vehicle = make_grid(short_route, 10.0), Vehicle()
    start = _zero_force_start(grid, vehicle)
    start.v_ref_mps = ScpSolver(grid, vehicle).run().speed_mps  # the first delta is that of the missing rows
    eps = 1.0  # above it: the stopping rule may hold at the first solve
    fine = ScpSolver(grid, vehicle, start=start).run(eps, evaluate=False)
    level = ScpSolver(grid, vehicle, start=start)
    level.relaxed_steers = True
    coarse = level.run(eps, evaluate=False)
    assert fine.converged and coarse.converged
    assert not any("violates" in n for n in fine.notes)
    assert fine.history[0].rows > coarse.history[0].rows  # solved again with the violated rows back
    assert fine.history[0].ipm_iterations > coarse.history[0].ipm_iterations
    assert any(n.startswith("SCP iteration 1: its solution violates") for n in coarse.notes)
