"""A sizing loop through the Python API: set_vehicle then run starts from the last optimum."""

import dataclasses

import numpy as np
import pytest
from conftest import TOL, rel

import socp
from socp import ScpSolver, Vehicle
from socp.core.evaluate import figures
from socp.core.optima import KEPT, KEPT_VALUES, Optima, secant_step, vehicle_distance
from socp.core.scp import EXTRAPOLATED_NOTE, RESTART_NOTE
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



def _objective(result) -> float:
    """The exact re-drive's headline figure: fuel, or battery energy without a generator."""
    s = result.summary(reference=False)
    return s["fuel_mj"] if "fuel_mj" in s else s["battery_energy_used_kwh"]


def _weighted_l1(grid, a, b) -> float:
    """eq. (25)'s measure of two profiles' difference (m/s)."""
    return float(np.sum(np.abs(a - b) * grid.node_weights_m) / grid.length_m)


def test_a_loop_there_and_back_lands_on_each_fresh_optimum(short_route, short_grid):
    """Battery scale 0.6 -> 5 -> 0.6 through one solver: every case converges and passes
    the exact re-check, and is a fresh socp.solve's optimum (fuel to the SCP's tolerance,
    speeds within eps); a size met before starts at its own optimum and needs one solve."""
    base = Vehicle()
    solver = ScpSolver(short_grid, base)
    assert solver.run().ok
    first: dict[float, socp.Result] = {}
    for scale in (0.6, 2.0, 5.0, 2.0, 0.6):
        bus = base.resized(battery_scale=scale)
        solver.set_vehicle(bus)
        result = solver.run()
        fresh = socp.solve(short_route, bus, ds=10.0)
        assert result.ok and result.optimum.verification.ok and fresh.ok
        assert rel(_objective(result), _objective(fresh)) < TOL["scp_from_another_start"]
        assert _weighted_l1(short_grid, result.speed_mps, fresh.speed_mps) <= result.eps_mps
        if scale in first:  # the way back
            assert result.iterations == 1
            assert _weighted_l1(short_grid, result.speed_mps, first[scale].speed_mps) <= result.eps_mps
        else:
            first[scale] = result
    # the loop moved the optimum a lot: far more than the stopping rule's eps
    assert _weighted_l1(short_grid, first[0.6].speed_mps, first[5.0].speed_mps) > 20 * first[0.6].eps_mps


def test_a_size_that_cannot_drive_the_route_then_one_that_can(short_route, short_grid):
    """A pack too small (its first convex problem infeasible) and a generator too small (the
    schedule refused by set_vehicle) leave the solver usable: the next size that can drive
    starts from the nearest verified optimum and lands on the fresh solve's optimum."""
    electric = socp.vehicle(powertrain="battery-electric", battery_energy_min_kwh=2, battery_energy_max_kwh=12,
                            auxiliary_power_kw=10)
    hybrid = Vehicle()
    for base, too_small, feasible, error in (
            (electric, {"battery_scale": 0.2}, {"battery_scale": 0.5}, socp.InfeasibleError),
            (hybrid, {"battery_scale": 0.3, "generator_scale": 0.2}, {"battery_scale": 0.3, "generator_scale": 0.3},
             socp.ScheduleError)):
        solver = ScpSolver(short_grid, base)
        assert solver.run().ok
        with pytest.raises(error):
            solver.set_vehicle(base.resized(**too_small))
            solver.run()
        bus = base.resized(**feasible)
        solver.set_vehicle(bus)
        assert np.array_equal(solver.v_ref, solver.optima.nearest(bus)) and solver.warm
        result = solver.run()
        fresh = socp.solve(short_route, bus, ds=10.0)
        assert result.ok and fresh.ok
        assert rel(_objective(result), _objective(fresh)) < TOL["scp_from_another_start"]
        assert _weighted_l1(short_grid, result.speed_mps, fresh.speed_mps) <= result.eps_mps


def test_the_nearest_optimum_is_that_of_the_nearest_vehicle():
    """Distances over the vehicle's numeric fields; another powertrain is never near; a
    vehicle solved again replaces its optimum; only the last KEPT are kept (fewer when
    their speeds would exceed KEPT_VALUES)."""
    base = Vehicle()
    assert vehicle_distance(base, base) == 0.0
    assert vehicle_distance(base, base.resized(battery_scale=2.0)) > vehicle_distance(base, base.resized(battery_scale=1.5)) > 0
    assert vehicle_distance(base, socp.vehicle(powertrain="battery-electric")) == np.inf
    store = Optima()
    assert store.nearest(base) is None
    for scale in (1.0, 2.0, 3.0):
        store.add(base.resized(battery_scale=scale), np.full(3, scale))
    assert store.nearest(base.resized(battery_scale=2.4))[0] == 2.0
    assert store.nearest(base.resized(battery_scale=2.6))[0] == 3.0
    assert store.nearest(socp.vehicle(powertrain="battery-electric")) is None
    store.add(base.resized(battery_scale=2.0), np.full(3, 7.0))
    assert len(store) == 3 and store.nearest(base.resized(battery_scale=2.0))[0] == 7.0
    for scale in np.linspace(4.0, 9.0, KEPT):
        store.add(base.resized(battery_scale=scale), np.full(3, scale))
    assert len(store) == KEPT and store.nearest(base)[0] == 4.0
    store.add(base, np.zeros(KEPT_VALUES // 2))  # on a large grid fewer
    assert len(store) == 2


def test_the_table_reference_of_a_warm_run_is_derived_on_first_use(short_grid):
    """From the last optimum set_vehicle does not derive the automatic reference; the
    result derives it when read (also after pickling, as a sweep's worker sends results)."""
    import pickle

    solver = ScpSolver(short_grid, Vehicle())
    solver.run()
    bigger = Vehicle().resized(battery_scale=1.5)
    solver.set_vehicle(bigger)
    assert callable(solver.v_table)
    result = solver.run()
    expected = initial_reference(short_grid, bigger)
    assert np.array_equal(pickle.loads(pickle.dumps(result)).reference_v_mps, expected)
    assert np.array_equal(result.reference_v_mps, expected) and not callable(result.__dict__["_table_reference_v"])


def test_a_loop_that_moves_the_optimum_steers_its_first_solves(short_route, short_grid):
    """Once a loop has moved the optimum by more than eps a case, the next case's first
    solve from another vehicle's optimum only steers (loose, never the stopping solve) and
    the rest are tight; the optimum is a fresh solve's. A size met before starts at its own
    optimum: tight from its first solve, which meets eq. (25)."""
    base = Vehicle()
    solver = ScpSolver(short_grid, base)
    assert solver.run().ok
    solver.set_vehicle(base.resized(battery_scale=0.6))
    first = solver.run()
    assert first.ok and first.history[0].tolerance == "final"  # nothing known yet: tight
    assert first.history[0].delta_mps > first.eps_mps  # it moved the optimum
    bus = base.resized(battery_scale=0.4)
    solver.set_vehicle(bus)
    assert solver.steer_first
    steered = solver.run()
    fresh = socp.solve(short_route, bus, ds=10.0)
    assert steered.ok and fresh.ok and steered.optimum.verification.ok
    assert steered.history[0].tolerance == "loose" and steered.iterations >= 2
    assert all(h.tolerance == "final" for h in steered.history[1:])
    assert rel(_objective(steered), _objective(fresh)) < TOL["scp_from_another_start"]
    assert _weighted_l1(short_grid, steered.speed_mps, fresh.speed_mps) <= steered.eps_mps
    solver.set_vehicle(base.resized(battery_scale=0.6))  # met before
    assert not solver.steer_first
    again = solver.run()
    assert again.ok and again.iterations == 1 and again.history[0].tolerance == "final"
    solver.set_vehicle(bus)
    assert not solver.steer_first  # the last case did not move the optimum
    solver.set_vehicle(base.resized(battery_scale=0.5))
    solver.steer_first = True  # as after a case that moved it: a single solve allowed is still tight
    single = solver.run(max_iterations=1)
    assert single.history[0].tolerance == "final"


def test_a_steering_solve_that_violates_a_left_out_row_is_not_repeated(short_route, short_grid):
    """1.0 -> 0.6 -> 0.4 battery scale: the 0.4 case's first solution (delta above eps, so it
    only steers) violates limit rows screening left out; they are put back for the next
    solve instead of solving that reference again, and the case still lands on a fresh
    solve's optimum, verified."""
    base = Vehicle()
    solver = ScpSolver(short_grid, base)
    assert solver.run().ok
    solver.set_vehicle(base.resized(battery_scale=0.6))
    assert solver.run().ok
    bus = base.resized(battery_scale=0.4)
    solver.set_vehicle(bus)
    result = solver.run()
    assert result.ok and result.optimum.verification.ok
    relaxed = [n for n in result.notes if "limit row(s) screening left out" in n]
    assert len(relaxed) == 1 and relaxed[0].startswith("SCP iteration 1:")
    first, second = result.history[:2]
    assert first.delta_mps > result.eps_mps and first.rows < second.rows  # the rows came back after it
    assert result.history[-1].rows == second.rows and result.history[-1].delta_mps <= result.eps_mps
    fresh = socp.solve(short_route, bus, ds=10.0)
    assert fresh.ok and rel(_objective(result), _objective(fresh)) < TOL["scp_from_another_start"]
    assert _weighted_l1(short_grid, result.speed_mps, fresh.speed_mps) <= result.eps_mps


def test_the_secant_step_is_along_one_line_of_sizes():
    """In log sizes: a battery scale 1 -> 2 -> 4 is one step on from 2 (t = 1), 1 -> 2 -> 3
    is log 1.5 / log 2 of it; two sizes moved in other proportions, another powertrain or a
    field that leaves 0 are on no line."""
    base = Vehicle()
    at = lambda x, y=1.0: base.resized(battery_scale=x, generator_scale=y)  # noqa: E731
    assert secant_step(at(4.0), at(2.0), at(1.0)) == pytest.approx(1.0, rel=1e-3)
    assert secant_step(at(3.0), at(2.0), at(1.0)) == pytest.approx(np.log(1.5) / np.log(2.0), rel=1e-3)
    assert secant_step(at(1.5), at(2.0), at(1.0)) == pytest.approx(-np.log(4 / 3) / np.log(2.0), rel=1e-3)
    assert secant_step(at(4.0, 2.0), at(2.0), at(1.0)) is None  # the generator moved too
    assert secant_step(at(4.0, 2.0), at(2.0, 1.5), at(1.0)) is None  # ... in another proportion
    assert secant_step(at(2.0, 2.0), at(1.5, 1.5), at(1.0, 1.0)) == pytest.approx(np.log(4 / 3) / np.log(1.5), rel=1e-3)
    assert secant_step(at(9.0), at(2.0), at(1.0)) is None  # more than EXTRAPOLATE_MAX steps on
    electric = socp.vehicle(powertrain="battery-electric")
    assert secant_step(electric, at(2.0), at(1.0)) is None
    aux = lambda p: dataclasses.replace(base, auxiliary_power_w=p)  # noqa: E731
    assert secant_step(aux(2e3), aux(1e3), aux(0.0)) is None  # log 0


def test_a_start_is_extrapolated_only_where_the_last_step_bore_it_out():
    """Speeds linear in log size: the secant through the two nearest is exactly the new
    optimum, clipped to the limits. Where the line bends (the step before was not predicted
    better than by its nearest optimum) the start is the nearest optimum; with one optimum
    on the line, or the vehicle's own kept, no extrapolation."""
    base = Vehicle()
    at = lambda x: base.resized(battery_scale=x)  # noqa: E731
    shape = np.array([0.0, 1.0, 2.0, 3.0, 0.0])
    lo, hi = np.zeros(5), np.full(5, 20.0)
    straight = Optima()
    for x in (1.0, 2.0, 4.0):
        straight.add(at(x), 5 + shape * np.log(x))
    v, how = straight.start(at(8.0), lo, hi)
    assert how == "extrapolated" and np.allclose(v, 5 + shape * np.log(8.0), atol=1e-2)
    v, how = straight.start(at(14.0), lo, np.full(5, 9.0))  # 1.8 steps on, clipped
    assert how == "extrapolated" and v.max() == 9.0
    assert straight.start(at(30.0), lo, hi)[1] == "nearest"  # 2.9 steps on: too far
    assert straight.start(at(2.0), lo, hi)[1] == "own"
    bent = Optima()
    for x, v in ((1.0, 5 + shape), (2.0, 5 + 3 * shape), (4.0, 5 + 3.5 * shape)):  # moved, then nearly not
        bent.add(at(x), v)
    v, how = bent.start(at(8.0), lo, hi)
    assert how == "nearest" and np.array_equal(v, 5 + 3.5 * shape)
    two = Optima()
    two.add(at(1.0), 5 + shape)
    two.add(at(2.0), 6 + shape)
    assert two.start(at(4.0), lo, hi)[1] == "nearest"
    assert Optima().start(at(4.0), lo, hi) == (None, "")


def test_an_extrapolated_start_lands_nearer_and_on_the_fresh_optimum(short_route, short_grid):
    """Battery scales 1.5-4 in steps on the short line: from the third case on the start is
    extrapolated, nearer each case's optimum than the nearest optimum (measured: 3-6 times),
    and every case is a fresh solve's optimum (fuel to the SCP's tolerance, speeds within eps)."""
    base = Vehicle()
    solver = ScpSolver(short_grid, base)
    assert solver.run().ok
    kinds = []
    for scale in (1.5, 2.0, 2.5, 3.0, 3.5, 4.0):
        bus = base.resized(battery_scale=scale)
        solver.set_vehicle(bus)
        start, near = solver.v_ref.copy(), solver.optima.nearest(bus)
        kinds.append(solver.start_kind)
        result = solver.run()
        fresh = socp.solve(short_route, bus, ds=10.0)
        assert result.ok and fresh.ok and result.optimum.verification.ok
        assert rel(_objective(result), _objective(fresh)) < TOL["scp_from_another_start"]
        assert _weighted_l1(short_grid, result.speed_mps, fresh.speed_mps) <= result.eps_mps
        if solver.start_kind == "extrapolated":
            assert _weighted_l1(short_grid, start, result.speed_mps) < 0.5 * _weighted_l1(short_grid, near, result.speed_mps)
            assert np.all(start >= short_grid.v_min_mps) and np.all(start <= short_grid.v_max_mps)
    assert kinds[:2] == ["nearest", "nearest"] and kinds[2:] == ["extrapolated"] * 4


def test_an_extrapolated_start_the_vehicle_cannot_follow_restarts_from_the_nearest(short_grid):
    """A first convex problem infeasible at an extrapolated start (here one made far too slow
    for the schedule) is solved again from the nearest optimum, not from the automatic
    reference; the notes say so and the case converges, verified."""
    base = Vehicle()
    solver = ScpSolver(short_grid, base)
    assert solver.run().ok
    for scale in (1.5, 2.0, 2.5):
        solver.set_vehicle(base.resized(battery_scale=scale))
        assert solver.run().ok
    bus = base.resized(battery_scale=3.0)
    solver.set_vehicle(bus)
    assert solver.start_kind == "extrapolated"
    solver.set_reference(0.2 * solver.v_ref)  # tangents that cut off every profile within the budgets
    infeasible = solver.solve_convex()[0]
    assert infeasible.infeasible
    result = solver.run()
    assert EXTRAPOLATED_NOTE in result.notes and RESTART_NOTE not in result.notes
    solver.set_vehicle(bus)  # again from the nearest (its own now): the first solve alone
    assert solver.start_kind == "own"
    alone = solver.run().history[0].ipm_iterations
    assert result.history[0].ipm_iterations > alone  # the infeasible solve's iterations counted in it
    assert result.ok and result.optimum.verification.ok


def _distance_field_by_field(a, b) -> float:
    """vehicle_distance's definition, one field at a time (the cached vectors' twin)."""
    from numbers import Real

    total = 0.0
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, Real) and isinstance(y, Real):
            scale = max(abs(x), abs(y))
            total += 0.0 if x == y else 1.0 if np.isinf(scale) else abs(x - y) / scale
        elif x != y:
            return np.inf
    return total


def test_the_cached_distance_is_the_field_by_field_one():
    """Vehicles that differ in sizes, in a field that is 0 in one, in an optional charge
    (None against a number) and in the powertrain: the cached vectors give each distance of
    the definition, to round-off."""
    base, electric = Vehicle(), socp.vehicle(powertrain="battery-electric")
    others = [base, base.resized(battery_scale=2.0), base.resized(battery_scale=0.5, generator_scale=1.5),
              dataclasses.replace(base, auxiliary_power_w=5e3), electric, electric.resized(battery_scale=1.5),
              dataclasses.replace(electric, battery_energy_start_j=0.5 * electric.battery_energy_max_j),
              *(dataclasses.replace(base.resized(battery_scale=x), decel_max_mps2=np.inf) for x in (1.0, 2.0, 4.0))]
    for a in others:
        for b in others:
            want = _distance_field_by_field(a, b)
            got = vehicle_distance(a, b)
            assert got == want if np.isinf(want) else abs(got - want) <= TOL["round_off"] * max(want, 1.0)
    # no deceleration limit (infinite) on both: the same vehicle is at 0, a resized one on a line
    free, free_2, free_4 = others[-3:]
    assert vehicle_distance(free, free) == 0.0 and 0 < vehicle_distance(free, free_2) < np.inf
    assert vehicle_distance(free, base) == 1.0
    assert secant_step(free_4, free_2, free) == pytest.approx(1.0, rel=1e-3)
    assert secant_step(free_4, free_2, base) is None  # a limit against none: no line
