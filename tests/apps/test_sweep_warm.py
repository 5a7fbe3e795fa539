"""Warm-started sweeps: a case starts from the nearest finished case's optimum in its worker;
the same optimum to the SCP tolerance as a cold start, in fewer iterations."""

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


def test_lanes_are_contiguous_runs_and_a_finished_lane_takes_the_end_of_the_longest():
    from socp.apps.sweep.backends import _lanes, _next_task

    lanes = _lanes(list(range(7)), 2)
    assert [list(x) for x in lanes] == [[0, 1, 2, 3], [4, 5, 6]]
    order = [_next_task(lanes, 1) for _ in range(4)]
    assert order == [4, 5, 6, 3]  # lane 1 done: the end of lane 0
    assert [_next_task(lanes, 0) for _ in range(4)] == [0, 1, 2, None]


def test_pool_workers_walk_their_own_lanes_warm(warm_and_cold):
    """On 2 processes each worker starts cold once and warm-starts every later case from its
    own finished ones; the optima are those of the in-process sweep to the SCP tolerance."""
    warm, _, _ = warm_and_cold
    seen = []
    rows = sweep(GRID, [SHORT], ds=10.0, workers=2, frame=False, on_row=seen.append)
    assert all(r["status"] == "optimal" for r in rows)
    assert 1 <= sum(not r["warm_start"] for r in seen) <= 2  # one cold start per worker at most
    inline = {r["case_id"]: r["fuel_mj"] for r in warm}
    for r in rows:
        assert rel(r["fuel_mj"], inline[r["case_id"]]) < TOL["scp_from_another_start"]


def test_cases_run_neighbour_to_neighbour_and_the_table_keeps_grid_order():
    """A crossed grid is walked as a snake: every case runs right after one that differs from
    it in one parameter by one step of that parameter's list; the returned table is in grid
    order."""
    from socp.apps.sweep import expand_cases
    from socp.apps.sweep.cases import blank_row

    grid = {"battery_scale": [0.6, 1.0, 1.5], "generator_scale": [0.8, 0.9, 1.0, 1.1], "mass_kg": [14e3, 15e3]}
    ran = []

    def record_only(task):
        ran.append(dict(task.params))
        return {**blank_row(task), "status": "optimal"}

    table = sweep(grid, [str(DATA / "short_line.toml")], ds=20.0, workers=0, _runner=record_only)
    assert [{k: r[k] for k in grid} for r in table] == expand_cases(grid)  # grid order
    assert sorted(map(str, ran)) == sorted(map(str, expand_cases(grid)))  # each case once
    steps = [[abs(grid[k].index(a[k]) - grid[k].index(b[k])) for k in grid] for a, b in zip(ran, ran[1:])]
    assert all(sorted(s) == [0, 0, 1] for s in steps), steps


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
