"""Warm-started sweeps: a case starts from finished cases' optima (its worker's own, or sent
with it by the sweep's planner); the same optimum to the SCP tolerance as a cold start, in
fewer iterations."""

import functools

import numpy as np
import pytest
from conftest import DATA, TOL, rel

from socp.model import Vehicle
from socp.apps.sweep import route_spec, run_case, sweep
from socp.apps.sweep.worker import _Entry, clear_cache, nearest_optimum, solve_on_route

SHORT = str(DATA / "short_line.toml")
GRID = {"battery_energy_max_kwh": [0.6, 0.9, 1.2, 2.4], "egu_power_max_kw": [140.0, 160.0, 180.0]}


@pytest.fixture(scope="module")
def warm_and_cold():
    seen = []
    clear_cache()  # no optimum of an earlier test's cases to start from
    warm = sweep(GRID, [SHORT, "dp_line"], ds=10.0, workers=0, frame=False, on_row=seen.append)
    cold = sweep(GRID, [SHORT, "dp_line"], ds=10.0, workers=0, frame=False,
                 _runner=functools.partial(run_case, warm=False))
    return warm, cold, seen


def test_same_optimum_as_cold_in_fewer_iterations(warm_and_cold):
    warm, cold, seen = warm_and_cold
    assert [r["status"] for r in warm] == [r["status"] for r in cold] == ["optimal"] * len(warm)
    for w, c in zip(warm, cold):
        assert rel(w["fuel_mj"], c["fuel_mj"]) < TOL["scp_from_another_start"]
    assert sum(r["iterations"] for r in warm) < sum(r["iterations"] for r in cold)
    # the first case of each route has nothing to start from; every later one does
    flags = {route: [r["warm_start"] for r in seen if r["route"] == route] for route in (SHORT, "dp_line")}
    assert all(f[0] is False and all(f[1:]) for f in flags.values())


def test_nearest_case_in_relative_parameters():
    entry = _Entry(None, None)
    for kwh, kw, tag in ((0.6, 140.0, 1), (2.4, 140.0, 2), (0.6, 200.0, 3)):
        entry.optima.append(({"battery_energy_max_kwh": kwh, "egu_power_max_kw": kw}, np.full(3, tag)))
    # 0.7 kWh is nearer 0.6 than 2.4 relatively; 150 kW nearer 140 than 200
    assert nearest_optimum(entry, {"battery_energy_max_kwh": 0.7, "egu_power_max_kw": 150.0})[0] == 1
    assert nearest_optimum(entry, {"battery_energy_max_kwh": 2.0, "egu_power_max_kw": 150.0})[0] == 2
    assert nearest_optimum(entry, {"battery_energy_max_kwh": 0.6, "egu_power_max_kw": 190.0})[0] == 3
    assert nearest_optimum(entry, {"mass_kg": 15000.0}) is None  # other parameters: no neighbour


def test_a_start_the_vehicle_cannot_follow_falls_back_to_the_automatic_reference():
    spec = route_spec(SHORT)
    cold = solve_on_route(spec, 10.0, Vehicle())
    crawl = np.full(cold.speed_mps.size, 0.2)  # tangent power limits there cut off any useful speed
    warm = solve_on_route(spec, 10.0, Vehicle(), crawl)
    assert warm.ok and rel(warm.summary(reference=False)["fuel_mj"],
                           cold.summary(reference=False)["fuel_mj"]) < TOL["scp_from_another_start"]
    assert any("restarted from the automatic reference" in note for note in warm.notes)


def test_nearest_case_weighs_each_parameter_by_how_far_it_moved_the_optimum():
    entry = _Entry(None, None)
    a = {"battery_energy_max_kwh": 0.8, "egu_power_max_kw": 150.0}
    b = {"battery_energy_max_kwh": 2.4, "egu_power_max_kw": 160.0}
    entry.optima.extend([(a, np.full(3, 1.0)), (b, np.full(3, 2.0))])
    query = {"battery_energy_max_kwh": 0.8, "egu_power_max_kw": 160.0}
    assert nearest_optimum(entry, query)[0] == 1  # nothing seen yet: relative differences alike
    entry.observe({**a, "battery_energy_max_kwh": 1.2}, a, 1e-4)  # a battery size barely moved the optimum
    entry.observe({**a, "egu_power_max_kw": 160.0}, a, 9.5e-3)  # the EGU power did
    entry.observe(a, b, 1.0)  # two parameters changed: says nothing about either, ignored
    assert set(entry.moves) == {"battery_energy_max_kwh", "egu_power_max_kw"}
    assert nearest_optimum(entry, query)[0] == 2  # the same EGU power, another battery
    w = entry.weights()
    assert w["mass_kg"] == w["egu_power_max_kw"]  # never seen alone: weighs as the heaviest


def _tasks(grid: dict, routes=("short",)):
    """Tasks of ``grid`` on stand-in routes (the planner reads only labels and parameters)."""
    from socp.apps.sweep import expand_cases
    from socp.apps.sweep.cases import RouteSpec, Task, case_key

    return [Task(case_key(r, c), RouteSpec(r, "route", r, r), tuple(c.items()), 10.0, Vehicle(), 1e-3, 20, True)
            for r in routes for c in expand_cases(grid)]


def test_a_case_is_placed_by_the_rank_of_its_values_per_route_and_vehicle_file():
    from socp.apps.sweep.order import grid_index

    tasks = _tasks({"vehicle": ["a.toml", "b.toml"], "battery_scale": [2.0, 1.0, 3.0]}, routes=("r1", "r2"))
    index = grid_index(tasks)
    places = [index[t.case_id] for t in tasks]
    assert [pos for _, pos in places[:3]] == [(1,), (0,), (2,)]  # sorted values, not list order
    assert len({group for group, _ in places}) == 4  # 2 routes x 2 vehicle files: no start across them


def _ranks(planner, tasks_run):
    """The rank of each start the planner sent (by how many optima went with it)."""
    from socp.apps.sweep.order import COLD, LINE, NEIGHBOUR, PARALLELOGRAM

    return [{0: COLD, 1: NEIGHBOUR, 2: LINE, 3: PARALLELOGRAM}[len(t.starts)] for t in tasks_run]


def test_one_worker_walks_a_cross_then_fills_the_grid_from_parallelograms():
    """On a 4 x 3 grid one worker needs a start of its own only for the first case; the cases
    of one line along each parameter (4 + 3 - 1) start from a neighbour or a line through two,
    every other case from the parallelogram of three finished ones, which go with it."""
    from socp.apps.sweep.order import COLD, PARALLELOGRAM, Planner

    grid = {"battery_scale": [0.6, 1.0, 1.5, 2.2], "generator_scale": [0.8, 0.9, 1.0]}
    tasks = _tasks(grid)
    planner = Planner(tasks)
    run = []
    while (task := planner.next()) is not None:
        run.append(task)
        planner.done(task, np.full(2, float(len(run))))
    ranks = _ranks(planner, run)
    assert ranks[0] == COLD and ranks.count(COLD) == 1
    assert ranks.count(PARALLELOGRAM) == 12 - (4 + 3 - 1)
    assert sorted(t.case_id for t in run) == sorted(t.case_id for t in tasks)  # each case once
    for task in run:
        if len(task.starts) == 3:  # a + b - c: a, b one step away in different parameters, c both
            here = dict(task.params)
            (a, _), (b, _), (c, _) = task.starts
            moved = [{k for k in here if dict(x)[k] != here[k]} for x in (a, b, c)]
            assert len(moved[0]) == len(moved[1]) == 1 and moved[0] != moved[1] and moved[2] == moved[0] | moved[1]


def test_a_failed_case_is_no_start():
    from socp.apps.sweep.order import Planner

    planner = Planner(_tasks({"battery_scale": [1.0, 2.0, 3.0]}))
    first = planner.next()
    planner.done(first, None)  # not optimal: no optimum
    assert planner.next().starts == ()


def test_the_second_worker_starts_at_the_far_end_of_the_first_ones_longest_line():
    """Two workers on one route: the second's cold case is the far end of the longest line
    through the first's (they meet on it); on two routes it starts the other route instead."""
    from socp.apps.sweep.order import Planner

    grid = {"battery_scale": [0.6, 1.0, 1.5, 2.2, 3.0], "generator_scale": [0.8, 0.9, 1.0, 1.1]}
    planner = Planner(_tasks(grid))
    assert [dict(planner.next(slot).params) for slot in (0, 1)] == [
        {"battery_scale": 0.6, "generator_scale": 0.8}, {"battery_scale": 3.0, "generator_scale": 0.8}]
    planner = Planner(_tasks(grid, routes=("r1", "r2")))
    assert [planner.next(slot).route.label for slot in (0, 1)] == ["r1", "r2"]


def test_a_start_from_three_finished_cases_is_their_parallelogram():
    from types import SimpleNamespace

    from socp.apps.sweep.worker import _parallelogram

    grid = SimpleNamespace(v_min_mps=np.zeros(3), v_max_mps=np.full(3, 12.0))
    entry = _Entry(grid, None)
    c = {"battery_scale": 1.0, "generator_scale": 0.8}
    a, b = {**c, "generator_scale": 0.9}, {**c, "battery_scale": 1.5}
    entry.optima.extend([(c, np.array([5.0, 6.0, 7.0])), (a, np.array([5.5, 6.0, 8.0]))])
    here = {"battery_scale": 1.5, "generator_scale": 0.9}
    assert _parallelogram(entry, here) is None  # two of the three: none
    entry.optima.append((b, np.array([4.0, 6.5, 11.0])))
    assert np.allclose(_parallelogram(entry, here), [4.5, 6.5, 12.0])  # 12.0: clipped at the limit


def test_the_optima_sent_with_a_task_start_a_worker_that_has_none():
    """A worker that finished nothing on the route starts from the optima its task brings
    (the planner's): warm, fewer SCP solves than cold, the same optimum to the SCP tolerance."""
    import dataclasses

    from socp.apps.sweep.cases import OPTIMUM

    tasks = _tasks({"battery_energy_max_kwh": [0.9, 1.2, 1.5]})
    spec = route_spec(SHORT)
    tasks = [dataclasses.replace(t, route=spec) for t in tasks]
    clear_cache()
    done = [run_case(t) for t in tasks[:2]]
    assert all(r["status"] == "optimal" for r in done)
    starts = tuple((t.params, r[OPTIMUM]) for t, r in zip(tasks, done))
    clear_cache()  # another worker: nothing of those cases here
    cold = run_case(tasks[2])
    clear_cache()
    warm = run_case(dataclasses.replace(tasks[2], starts=starts))
    assert warm["warm_start"] and not cold["warm_start"]
    assert warm["iterations"] < cold["iterations"]
    assert rel(warm["fuel_mj"], cold["fuel_mj"]) < TOL["scp_from_another_start"]


def test_pool_workers_start_warm_from_each_others_optima(warm_and_cold):
    """On 2 processes each worker starts cold once at most and every later case warm from
    finished optima (either worker's, sent by the planner); every optimum is that of a solve
    from the automatic reference to the SCP tolerance."""
    _, cold, _ = warm_and_cold
    seen = []
    rows = sweep(GRID, [SHORT], ds=10.0, workers=2, frame=False, on_row=seen.append)
    assert all(r["status"] == "optimal" for r in rows)
    assert 1 <= sum(not r["warm_start"] for r in seen) <= 2  # one cold start per worker at most
    fresh = {r["case_id"]: r["fuel_mj"] for r in cold}
    for r in rows:
        assert rel(r["fuel_mj"], fresh[r["case_id"]]) < TOL["scp_from_another_start"]


def test_cases_run_next_to_finished_ones_and_the_table_keeps_grid_order():
    """In this process (one worker) every case after the first runs when a case one step of
    one parameter's list from it has finished; the returned table is in grid order."""
    from socp.apps.sweep import expand_cases
    from socp.apps.sweep.cases import blank_row

    grid = {"battery_scale": [0.6, 1.0, 1.5], "generator_scale": [0.8, 0.9, 1.0, 1.1], "mass_kg": [14e3, 15e3]}
    ran = []

    def record_only(task):
        ran.append(dict(task.params))
        return {**blank_row(task), "status": "optimal", "_optimum_speed_mps": np.zeros(1)}

    table = sweep(grid, [str(DATA / "short_line.toml")], ds=20.0, workers=0, _runner=record_only)
    assert [{k: r[k] for k in grid} for r in table] == expand_cases(grid)  # grid order
    assert all("_optimum_speed_mps" not in r for r in table)  # the planner's, never a column
    assert sorted(map(str, ran)) == sorted(map(str, expand_cases(grid)))  # each case once

    def steps(a, b):
        return sorted(abs(grid[k].index(a[k]) - grid[k].index(b[k])) for k in grid)

    assert all(any(steps(case, before) == [0, 0, 1] for before in ran[:i]) for i, case in enumerate(ran) if i)


def test_the_sweeps_default_iteration_limit_is_the_solvers():
    """The sweep names the SCP's iteration limit without importing the solver (socp.defaults):
    the same number as the solver's own default."""
    import inspect

    from socp.core.scp import DEFAULT_MAX_ITERATIONS

    assert inspect.signature(sweep).parameters["max_iterations"].default == DEFAULT_MAX_ITERATIONS


def test_a_start_on_a_line_through_two_finished_cases_is_extrapolated_from_them():
    """Two finished cases that differ in the one parameter a new case moves: its start is the
    line through their optima (clipped to the grid's limits); no such pair: no extrapolation."""
    from types import SimpleNamespace

    from socp.apps.sweep.worker import _extrapolated

    grid = SimpleNamespace(v_min_mps=np.zeros(3), v_max_mps=np.array([0.0, 10.0, 12.0]))
    entry = _Entry(grid, None)
    a, b = {"egu_power_max_kw": 160.0, "mass_kg": 15e3}, {"egu_power_max_kw": 170.0, "mass_kg": 15e3}
    entry.optima.extend([(a, np.array([0.0, 8.0, 9.0])), (b, np.array([0.0, 8.5, 11.0]))])
    ahead = _extrapolated(entry, (b, entry.optima[1][1]), {**b, "egu_power_max_kw": 180.0})
    assert np.allclose(ahead, [0.0, 9.0, 12.0])  # 13 m/s past the grid's 12: clipped
    between = _extrapolated(entry, (b, entry.optima[1][1]), {**b, "egu_power_max_kw": 165.0})
    assert np.allclose(between, [0.0, 8.25, 10.0])  # half-way: interpolated
    assert _extrapolated(entry, (b, entry.optima[1][1]), {**b, "egu_power_max_kw": 180.0, "mass_kg": 16e3}) is None
    assert _extrapolated(entry, (b, entry.optima[1][1]), {**b, "mass_kg": 16e3}) is None  # no pair along mass
