"""Sizing: the optimum against a grid, the cost formula, the gradient, the walls, the file
and its one-line errors, the command."""

import json

import numpy as np
import pytest
from conftest import DATA, TOL, rel

import socp
from socp.apps.sizing.search import _Evaluations, size
from socp.apps.sizing.routes import InlineRoutes, ProcessRoutes, route_runner
from socp.apps.sizing.spec import load_size_file, sizing_problem
from socp.apps.sweep import sweep
from socp.apps.sweep.worker import clear_cache
from socp.cli import main
from socp.errors import InfeasibleError
from socp.model import InputError

SHORT = str(DATA / "short_line.toml")
DS = 20.0
COST = {"battery_eur_per_kwh": 1500.0, "generator_eur_per_kw": 43.0, "fuel_eur_per_l": 1.6, "service_years": 5,
        "interest_rate": 0.05, "annual_km": 70000}
BOUNDS = {"battery_scale": [0.5, 4.0], "generator_scale": [0.3, 1.5]}


def _by_hand(fuel_mj_by_route, distance_m_by_route, x, y, cost=COST):
    """The total cost per 100 km, written out from the issue's formula."""
    spread = (1 + cost["interest_rate"] * (cost["service_years"] + 1) / 2) / (cost["service_years"] * cost["annual_km"]) * 100
    energy = np.mean([f * 1e6 / 35.8e6 * cost["fuel_eur_per_l"] / d * 1e5
                      for f, d in zip(fuel_mj_by_route, distance_m_by_route)])
    return energy + (cost["battery_eur_per_kwh"] * 1.2 * x + cost["generator_eur_per_kw"] * 180 * y) * spread


@pytest.fixture(scope="module", autouse=True)
def fresh_worker_cache():
    """In-process sizing leaves its routes' solvers in this thread's cache: later tests
    (the sweep's count of reused solvers) expect none."""
    yield
    clear_cache()


@pytest.fixture(scope="module")
def sized():
    return size([SHORT], BOUNDS, COST, ds=DS, workers=0, profile_points=3)


def test_optimum_at_or_below_the_best_grid_case(sized):
    grid = {"battery_scale": list(np.linspace(0.5, 4.0, 5)), "generator_scale": list(np.linspace(0.3, 1.5, 4))}
    rows = sweep(grid, [SHORT], ds=DS, workers=0, frame=False)
    assert all(r["status"] == "optimal" for r in rows)
    best_grid = min(_by_hand([r["fuel_mj"]], [1400.0], r["battery_scale"], r["generator_scale"]) for r in rows)
    assert sized.ok and sized.best.total <= best_grid * (1 + 1e-3)
    assert sized.iterations >= 1 and len(sized.history) < 20  # an optimiser, not a grid
    for route in sized.best.routes:  # the chosen sizes' solves converged and verified exactly
        assert route["ok"] and route["converged"] and route["verified"]


def test_cost_breakdown_is_the_formula(sized):
    d = sized.to_dict()
    x, y = d["sizes"]["battery_scale"], d["sizes"]["generator_scale"]
    route = d["routes"][0]
    by_hand = _by_hand([route["fuel_mj"]], [route["distance_m"]], x, y)
    assert rel(d["cost"]["total_cost_eur_per_100km"], by_hand) < TOL["round_off"]
    assert d["cost"]["total_cost_eur_per_100km"] == pytest.approx(
        d["cost"]["energy_cost_eur_per_100km"] + d["cost"]["battery_cost_eur_per_100km"]
        + d["cost"]["generator_cost_eur_per_100km"], rel=TOL["round_off"])
    assert d["components"]["battery"]["size_kwh"] == pytest.approx(1.2 * x)
    assert d["components"]["generator"]["size_kw"] == pytest.approx(180 * y)
    assert route["verified"] and route["weight"] == 1.0
    json.dumps(d, allow_nan=False)  # JSON as written


def test_profiles_pass_through_the_optimum(sized):
    for key, rows in sized.profiles.items():
        values = [r["value"] for r in rows]
        assert values == sorted(values) and sized.sizes[key] in values
        assert min(r["total_cost_eur_per_100km"] for r in rows if r["feasible"]) >= sized.best.total * (1 - 1e-4)


def test_gradient_is_the_sensitivities_in_eur_per_100km():
    # energy part: the solve's sensitivities, held to the finite differences of full solves
    # as the sensitivities themselves are (3 %, tests/core/test_sensitivity.py); components: exact
    problem = sizing_problem([SHORT], BOUNDS, COST, ds=10.0)
    evaluate = _Evaluations(problem, InlineRoutes(), 1e-3, 20, None)
    # the differences: full solves converged far below what the step moves, and a step where
    # the cost is still straight (battery: 0.05 was 5 % off the limit, 0.002 1e-5)
    tight = _Evaluations(problem, InlineRoutes(), 1e-6, 30, None)
    here = {"battery_scale": 1.0, "generator_scale": 1.0}
    point = evaluate(here)
    for key, h in (("battery_scale", 0.002), ("generator_scale", 0.002)):
        up, down = (tight({**here, key: here[key] + s * h}, gradient=False).cost for s in (1, -1))
        component = key.removesuffix("_scale") + "_cost_eur_per_100km"
        assert (up[component] - down[component]) / (2 * h) == pytest.approx(
            point.components[key.removesuffix("_scale")]["per_scale_eur_per_100km"], rel=1e-9)
        fd = (up["energy_cost_eur_per_100km"] - down["energy_cost_eur_per_100km"]) / (2 * h)
        energy = point.gradient[key] - point.components[key.removesuffix("_scale")]["per_scale_eur_per_100km"]
        assert energy == pytest.approx(fd, rel=0.03), key


def test_infeasible_start_moves_to_the_largest_sizes_and_walls_hold():
    # at (1, 0.15) the short line's first interval cannot be driven; at (4, 0.15) it can
    result = size([SHORT], {"battery_scale": [0.2, 4.0], "generator_scale": [0.1, 0.15]}, COST, ds=DS, workers=0)
    first, second = result.history[:2]
    assert not first.feasible and second.sizes == {"battery_scale": 4.0, "generator_scale": 0.15}
    assert result.ok and result.best.total <= second.total
    with pytest.raises(InfeasibleError, match="no size within the bounds drives every route"):
        size([SHORT], {"battery_scale": [0.2, 0.5], "generator_scale": [0.1, 0.15]}, COST, ds=DS, workers=0)


def test_weights_and_a_battery_electric_bus():
    bev = socp.vehicle(powertrain="battery-electric")
    cost = {"battery_eur_per_kwh": 300.0, "electricity_eur_per_kwh": 0.25, "service_years": 10, "annual_km": 60000}
    result = size([SHORT, "dp_line"], {"battery_scale": [0.5, 1.5]}, cost, weights=[3, 1], ds=DS, vehicle=bev,
                  workers=0)
    assert result.ok and [r["weight"] for r in result.to_dict()["routes"]] == [0.75, 0.25]
    energy = 0.0
    for r, w in zip(result.best.routes, (0.75, 0.25)):
        grid_kwh = r["figures"]["battery_energy_used_kwh"] / bev.charger_efficiency
        assert r["energy_cost_eur_per_100km"] == pytest.approx(grid_kwh * 0.25 / r["figures"]["distance_m"] * 1e5)
        energy += w * r["energy_cost_eur_per_100km"]
    assert result.best.cost["energy_cost_eur_per_100km"] == pytest.approx(energy)
    assert "generator" not in result.best.components


@pytest.mark.parametrize("size_table, cost_table, message", [
    ("battery_scale = [4.0, 0.5]", "", "[size] battery_scale: the lower bound 4.0 is not below the upper bound 0.5"),
    ("battery_scal = [0.5, 4.0]", "", "unknown key 'battery_scal'; did you mean 'battery_scale'?"),
    ("battery_scale = [0.5]", "", "battery_scale: expected [lower, upper]"),
    ("generator_scale = [0.6, 1.5]", "generator_eur_per_kw", "'generator_eur_per_kw' is missing (the generator is sized)"),
    ("battery_scale = [0.5, 4.0]", "fuel_eur_per_l", "'fuel_eur_per_l' is missing"),
    ("battery_scale = [0.5, 4.0]", "annual_km", "'annual_km' is missing"),
])
def test_file_errors_name_the_key(tmp_path, size_table, cost_table, message):
    costs = "\n".join(f"{k} = {v}" for k, v in COST.items() if k != cost_table)
    path = tmp_path / "size.toml"
    path.write_text(f'routes = ["{SHORT}"]\nds = {DS}\n[size]\n{size_table}\n[cost]\n{costs}\n')
    with pytest.raises(InputError) as err:
        size(**load_size_file(path))
    assert message in str(err.value) and "\n" not in str(err.value)


def test_hydrogen_price_for_a_fuel_cell_and_no_generator_on_a_battery_bus():
    with pytest.raises(InputError, match="'hydrogen_eur_per_kg' is missing"):
        sizing_problem([SHORT], {"generator_scale": [0.5, 1.5]}, COST, vehicle={"powertrain": "fuel-cell"})
    with pytest.raises(InputError, match="generator_scale: a battery-electric bus has no generator"):
        sizing_problem([SHORT], {"generator_scale": [0.5, 1.5]}, {**COST, "electricity_eur_per_kwh": 0.25},
                       vehicle={"powertrain": "battery-electric"})
    with pytest.raises(InputError, match="unknown key 'fuel_eur_per_litre'; did you mean 'fuel_eur_per_l'"):
        sizing_problem([SHORT], BOUNDS, {**COST, "fuel_eur_per_litre": 1.6})


def test_cli_writes_json_and_figure(tmp_path, capsys):
    path = tmp_path / "size.toml"
    costs = "\n".join(f"{k} = {v}" for k, v in COST.items())
    path.write_text(f'routes = ["{SHORT}"]\nds = {DS}\n[size]\nbattery_scale = [0.5, 4.0]\n[cost]\n{costs}\n')
    out = tmp_path / "out"
    assert socp.size is size
    assert main(["size", str(path), "--out", str(out), "--json", "--workers", "0"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert set(d) >= {"sizes", "cost", "components", "routes", "iterations", "wall_time_s", "produced_by"}
    assert set(d["cost"]) == {"total_cost_eur_per_100km", "energy_cost_eur_per_100km", "battery_cost_eur_per_100km",
                              "generator_cost_eur_per_100km"}
    assert json.loads((out / "size.json").read_text())["sizes"] == d["sizes"]
    assert (out / "size_cost.png").stat().st_size > 10_000
    assert main(["size", str(path), "--out", str(out), "--workers", "0", "--no-plot"]) == 0
    text = capsys.readouterr().out
    assert "battery_scale" in text and "total" in text and "converged and verified: yes" in text


def test_cli_error_is_one_line(tmp_path, capsys):
    path = tmp_path / "size.toml"
    path.write_text(f'routes = ["{SHORT}"]\n[size]\nbattery_scale = [4, 0.5]\n[cost]\nbattery_eur_per_kwh = 1\n')
    assert main(["size", str(path), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("socp: error: ") and "battery_scale" in err and "\n" not in err


@pytest.mark.slow
def test_process_workers_and_dask_match_inline(tmp_path):
    inline = size([SHORT, "dp_line"], BOUNDS, COST, ds=DS, workers=0)
    pooled = size([SHORT, "dp_line"], BOUNDS, COST, ds=DS, workers=2)
    assert pooled.ok and pooled.best.total == pytest.approx(inline.best.total, rel=TOL["scp_from_another_start"])
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as c:
        on_dask = size([SHORT, "dp_line"], BOUNDS, COST, ds=DS, scheduler=c.scheduler_address)
    assert on_dask.ok and on_dask.best.total == pytest.approx(inline.best.total, rel=TOL["scp_from_another_start"])


def test_one_route_solve_at_a_time_runs_in_this_process():
    """A worker process would only add its start and imports: one job at a time (one route,
    one size a round) runs here whatever ``workers`` says; two at once go to two workers."""
    assert isinstance(route_runner(1, 2, None), InlineRoutes)
    assert isinstance(route_runner(1, None, None), InlineRoutes)
    assert isinstance(route_runner(2, 0, None), InlineRoutes)
    runner = route_runner(1, 2, None, jobs=2)  # one day, two sizes a round
    try:
        assert isinstance(runner, ProcessRoutes) and runner.slots == 2
    finally:
        runner.close()
