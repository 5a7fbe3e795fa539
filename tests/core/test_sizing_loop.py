"""A sizing loop through the Python API: set_vehicle then run starts from the last optimum."""

import numpy as np
from conftest import TOL, rel

import socp
from socp import ScpSolver, Vehicle
from socp.core.evaluate import figures
from socp.core.reference import initial_reference


def test_set_vehicle_starts_from_the_last_optimum(short_route, short_grid):
    """The next run starts at the previous verified optimum, its first solve already tight;
    it needs fewer solves than a start from the automatic reference, lands on the same
    optimum as a fresh solve, and the table's reference column stays the automatic one."""
    base = Vehicle()
    solver = ScpSolver(short_grid, base)
    first = solver.run()
    assert first.ok
    bigger = base.resized(battery_scale=1.5)
    solver.set_vehicle(bigger)
    assert np.array_equal(solver.v_ref, first.speed_mps)
    warm = solver.run()
    assert warm.history[0].tolerance == "final"
    cold_solver = ScpSolver(short_grid, base)
    cold_solver.run()
    cold_solver.set_vehicle(bigger, v_ref=None)  # the automatic reference, as before
    cold = cold_solver.run()
    fresh = socp.solve(short_route, bigger, ds=10.0)
    assert warm.ok and cold.ok and fresh.ok
    assert warm.iterations < cold.iterations
    assert rel(warm.summary()["fuel_mj"], fresh.summary()["fuel_mj"]) < TOL["update_vs_fresh"]
    assert np.array_equal(warm.reference_v_mps, initial_reference(short_grid, bigger))
    # without a verified optimum there is nothing to start from: the automatic reference
    empty = ScpSolver(short_grid, base)
    empty.set_vehicle(bigger)
    assert np.array_equal(empty.v_ref, initial_reference(short_grid, bigger)) and not empty.warm


def test_a_loop_keeps_the_redrive_solver(short_route, short_grid):
    """The exact re-drive's Clarabel solver is kept across runs of one ScpSolver (no set-up
    after the first), and the re-drive it gives is the one a fresh solver gives."""
    solver = ScpSolver(short_grid, Vehicle())
    assert solver.run().optimum.clarabel_setup_time_s > 0
    bigger = Vehicle().resized(battery_scale=2.0)
    solver.set_vehicle(bigger)
    kept = solver.run()
    assert kept.ok and kept.optimum.clarabel_setup_time_s == 0.0
    fresh = socp.evaluate_profile(short_grid, bigger, kept.speed_mps)
    assert rel(kept.summary()["fuel_mj"], figures(short_grid, bigger, fresh)["fuel_mj"]) < 1e-12
    solver.release()
    assert solver._redrive_solvers == {}

