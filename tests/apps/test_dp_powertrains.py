"""The DP of the exact model for every powertrain (issue 30): the battery-electric, fuel-cell
and plug-in example buses (10 kW of auxiliary load) on a two-interval line with payload
(tests/data/dp_payload_line.toml), each on its own objective: battery energy, hydrogen,
energy cost.

Measured at ds = 20 m (the grids below; SCP warm 0.05-0.1 s): battery-electric speed only,
41 levels: +0.19 % (0.2 s); fuel cell 41 levels x 41 battery points over +-1 kWh: +0.46 %
(3 s); plug-in 41 x 41 over its reach below the full start charge: +0.49 % (1.5 s). At the
default grid (ds 10 m, 81 x 81, the slow test) see the README's table.

The DP is an exact, verified solution of the original problem; the SCP's optimum is that of
the convexified problem, whose tangent limits are conservative. The DP may come out below
the SCP only where those tangents cost the SCP something, or by the solvers' tolerances:
``GRID_TOL`` (never reached: every gap measured is positive)."""

import argparse
import json

import numpy as np
import pytest
from conftest import DATA, TOL

import socp
from socp.apps.dp import kernels as K
from socp.apps.dp.solve import _params, battery_reach, needs_battery_state, segment_columns, solve_dp, stop_drains_j
from socp.cli import dp as cli_dp
from socp.cli.options import load_vehicle_option
from socp.core.verify import verify
from socp.errors import InputError
from socp.model import load_route, make_grid, route_from_mapping
from socp.model.physics import em_force_bounds_n, segment_times_s, traction_force_n
from socp.model.units import KWH_J

EXAMPLES = DATA.parents[1] / "examples" / "vehicles"
DS = 20.0
GAP_BOUND = 1.5e-2  # issue 30's bound; measured +0.19 to +0.49 % on the grids below
GRID_TOL = 0.05e-2  # how far the DP may fall below the SCP (module docstring)

# example file, the objective's key, the DP grid (n_speed, n_battery, battery range kWh or None)
CASES = {
    "battery_electric_bus": ("battery_energy_used_kwh", (41, 41, None)),
    "fuel_cell_bus": ("hydrogen_kg", (41, 41, 1.0)),
    "plug_in_bus": ("cost_eur", (41, 41, None)),
}


@pytest.fixture(scope="module")
def route():
    return load_route(DATA / "dp_payload_line.toml")


def _bus(name):
    return load_vehicle_option(str(EXAMPLES / f"{name}.toml"))


@pytest.fixture(scope="module")
def solved(route):
    """Per example bus: (vehicle, SCP summary, DP result)."""
    out = {}
    for name, (key, (n_speed, n_battery, range_kwh)) in CASES.items():
        bus = _bus(name)
        scp = socp.solve(route, bus, ds=DS)
        assert scp.ok, (name, scp.status)
        dp = solve_dp(route, bus, DS, n_speed=n_speed, n_battery=n_battery,
                      battery_range_j=None if range_kwh is None else range_kwh * KWH_J)
        out[name] = (bus, scp.summary(), dp)
    return out


def test_the_route_has_payload_and_the_buses_auxiliary_load(route):
    assert np.all(route.payload_kg > 0) and np.all(route.dwell_s > 0)
    for name in CASES:
        assert _bus(name).auxiliary_power_w == 10e3


@pytest.mark.parametrize("name", list(CASES))
def test_gap_on_the_powertrains_own_objective(solved, name):
    bus, scp, dp = solved[name]
    key = CASES[name][0]
    assert dp.objective_key == key
    assert dp.verified and dp.stretched_verified, dp.own_verification.describe()
    assert not dp.range_touched
    gap = (dp.objective - scp[key]) / scp[key]
    assert -GRID_TOL <= gap < GAP_BOUND, gap
    assert (dp.objective_own_split - scp[key]) / scp[key] >= -GRID_TOL
    assert (dp.objective_stretched - scp[key]) / scp[key] >= -GRID_TOL
    assert abs(dp.objective_stretched - scp[key]) < GAP_BOUND * scp[key]
    # the exact re-solved split of the DP's own profile can only be better than its own split (to
    # Clarabel's tolerance: the plug-in's is its own to 4e-9)
    assert dp.objective <= dp.objective_own_split * (1 + 1e-7)


@pytest.mark.parametrize("name", list(CASES))
def test_own_split_passes_the_exact_verification_with_auxiliary_load_and_payload(route, solved, name):
    bus, _, dp = solved[name]
    grid = make_grid(route, DS)
    check = verify(grid, bus, dp.v_mps, dp.f_m_n, dp.f_g_n, dp.f_b_n, float(dp.battery_j[0]))
    assert check.ok, check.describe()
    assert np.all(dp.interval_times_s <= grid.budget_s) and np.all(dp.slack_s < 1.0)
    # what the battery gave: the segments' battery energy and every dwell's auxiliary drain
    drains = stop_drains_j(grid, bus)
    assert drains == pytest.approx(bus.dwell_battery_power_w * route.dwell_s)
    used = float(np.sum(dp.f_b_n * grid.ds_m) + np.sum(drains))
    assert dp.battery_j[0] - check.battery_end_j == pytest.approx(used, rel=1e-9, abs=1e-3)
    if bus.charge_sustaining:
        assert check.battery_end_j == pytest.approx(dp.battery_j[0], abs=1e-3)
    else:
        assert dp.battery_j[0] == bus.battery_start_j and check.battery_end_j >= bus.battery_end_min_j
    assert np.max(dp.battery_j) <= bus.battery_energy_max_j + 1e-6


def test_battery_electric_dp_is_speed_only_where_the_window_cannot_bind(route, solved):
    bus, _, dp = solved["battery_electric_bus"]
    assert not dp.battery_state and dp.n_battery == 0 and "cannot bind" in dp.states_note
    assert not needs_battery_state(route, bus, DS)
    reach = battery_reach(make_grid(route, DS), bus)
    assert reach.up_j == 0.0  # the route never gives back more than the road took: no rise above the full start
    assert reach.down_j < bus.battery_start_j - bus.battery_end_min_j
    # the battery covers the whole demand with its smallest feasible force: its own split is the optimal one
    assert dp.objective_own_split == pytest.approx(dp.objective, rel=1e-6)
    assert np.all(dp.f_g_n == 0.0)
    # the battery-state DP (the generator's kernels without a generator) finds about the same profile; its
    # coarser battery grid (1 MJ steps) bends the value near the full charge and costs it a little
    both = solve_dp(route, bus, DS, n_speed=41, n_battery=21, battery_state=True)
    assert both.battery_state and both.verified
    assert dp.objective <= both.objective < dp.objective * (1 + 0.5e-2)


def test_battery_electric_dp_keeps_the_battery_state_where_the_window_might_bind():
    """A full battery at the top of a 6 % descent: regeneration could overfill it."""
    down = route_from_mapping({
        "name": "descent", "stops": [{"position_m": 0.0}, {"position_m": 500.0, "max_time_s": 55.0, "dwell_s": 10.0}],
        "speed_limit": {"position_m": [0.0], "kmh": [50.0]}, "grade": {"position_m": [0.0, 500.0], "percent": [-6.0, -6.0]}})
    bus = _bus("battery_electric_bus")
    assert needs_battery_state(down, bus, DS)
    with pytest.raises(InputError, match="needs the battery state: .*might bind"):
        solve_dp(down, bus, DS, n_speed=11, battery_state=False)
    dp = solve_dp(down, bus, DS, n_speed=41, n_battery=21)
    assert dp.battery_state and dp.verified and dp.battery_high_j == 0.0  # the grid's top is the full window
    assert np.max(dp.battery_j) <= bus.battery_energy_max_j + 1e-6
    scp = socp.solve(down, bus, ds=DS).summary()["battery_energy_used_kwh"]
    assert abs(dp.objective - scp) < 1e-3 * abs(scp) + 1e-4  # kWh: the descent nearly pays for the trip (0.028 kWh)


def test_plug_in_end_value_is_its_grid_price_in_fuel(route, solved):
    bus, scp, dp = solved["plug_in_bus"]
    assert dp.battery_state and dp.battery_high_j == 0.0  # starts full: the grid's top is the window's
    fig = dp.evaluation
    litres = fig.verification.fuel_j / bus.fuel_heating_value_j_per_l
    grid_kwh = (fig.battery_j[0] - fig.verification.battery_end_j) / KWH_J / bus.charger_efficiency
    assert dp.objective == pytest.approx(litres * bus.fuel_price_eur_per_l + grid_kwh * bus.electricity_price_eur_per_kwh,
                                         rel=TOL["round_off"])
    assert dp.fuel_mj > 0 and scp["fuel_mj"] > 0


@pytest.mark.parametrize("name", ["fuel_cell_bus", "plug_in_bus"])
def test_segment_kernel_with_auxiliary_load_and_payload(route, name):
    """kernels.segment against model.physics and the verification's demand: the payload's
    mass in the inertia and road force, ``P_aux dt / ds`` in the electric demand."""
    bus = _bus(name)
    grid = make_grid(route, DS)
    p = _params(bus)
    froad = segment_columns(grid, bus)
    assert np.all(froad[:, K.PAYLOAD] == grid.payload_kg) and np.any(froad[:, K.DRAIN] > 0)
    rng = np.random.default_rng(30)
    v = rng.uniform(0.2, 1.0, grid.n_nodes) * grid.v_max_mps
    v[grid.is_stop] = 0.0
    f_t = traction_force_n(bus, grid, v * v)
    lo, hi = em_force_bounds_n(bus, grid, v)
    dt = segment_times_s(grid, v)
    n_ok = 0
    for k in range(grid.n_segments):
        ok, fm, y, c, vb, t, fb_lo, fb_hi, r1 = K.segment(v[k], v[k + 1], grid.ds_m[k], froad[k], p)
        if not ok:
            continue
        n_ok += 1
        assert fm == pytest.approx(max(f_t[k], lo[k]), rel=TOL["round_off"], abs=1e-9) and f_t[k] <= hi[k] + 1e-9
        eta = bus.em_efficiency
        assert y == pytest.approx(max(eta * fm, fm / eta) + bus.auxiliary_power_w * dt[k] / grid.ds_m[k],
                                  rel=TOL["round_off"])
    assert n_ok > grid.n_segments // 3


def test_a_timetable_route_is_refused(route):
    from dataclasses import replace

    with pytest.raises(InputError, match="timetable"):
        solve_dp(replace(route, timetable=True), _bus("fuel_cell_bus"), DS, n_speed=11, n_battery=11)


def test_an_arrive_by_route_is_refused():
    by = route_from_mapping({"stops": [{"position_m": 0.0}, {"position_m": 560.0, "max_time_s": 60.0, "dwell_s": 10.0},
                                       {"position_m": 1200.0, "max_time_s": 68.0, "arrive_by_s": 150.0}],
                             "speed_limit": {"position_m": [0.0], "kmh": [50.0]}})
    with pytest.raises(InputError, match="arrive-by"):
        solve_dp(by, _bus("plug_in_bus"), DS, n_speed=11, n_battery=11)


def _cli(argv):
    parser = argparse.ArgumentParser(prog="socp")
    cli_dp.add_parser(parser.add_subparsers(dest="command"))
    return cli_dp.run(parser.parse_args(["validate-dp", *argv]))


def test_validate_dp_json_gap_is_on_battery_energy(capsys):
    code = _cli([str(DATA / "dp_payload_line.toml"), "--vehicle", str(EXAMPLES / "battery_electric_bus.toml"),
                 "--ds", "20", "--n-speed", "41", "--json"])
    text = capsys.readouterr().out
    out = json.loads(text)
    assert code == 0 and out["ok"] and "NaN" not in text
    assert out["objective"] == {"label": "battery energy", "key": "battery_energy_used_kwh", "unit": "kWh"}
    assert out["scp"]["fuel_mj"] is None and out["dp"]["fuel_mj"] is None  # a battery bus burns none
    gap = 100 * (out["dp"]["objective"] - out["scp"]["objective"]) / out["scp"]["objective"]
    assert out["gap_percent"] == pytest.approx(gap) and 0 < out["gap_percent"] < 100 * GAP_BOUND
    assert out["dp"]["battery_state"] is False and out["dp"]["n_battery"] == 0


def test_validate_dp_text_names_hydrogen(capsys):
    code = _cli([str(DATA / "dp_payload_line.toml"), "--vehicle", str(EXAMPLES / "fuel_cell_bus.toml"), "--ds", "20",
                 "--n-speed", "21", "--n-battery", "21", "--battery-range-kwh", "1"])
    text = capsys.readouterr().out
    assert code == 0
    assert "hydrogen (kg)" in text and "% of the SCP hydrogen" in text and "+-1.00 kWh" in text
    scp_row = next(line for line in text.splitlines() if line.startswith("SCP, convexified"))
    assert float(scp_row.split()[-3]) == pytest.approx(0.0929, rel=2e-2)  # kg


def test_bad_battery_range_is_one_line_error(capsys):
    from socp.cli import main

    assert main(["validate-dp", "--battery-range-kwh", "0"]) == 1
    err = capsys.readouterr().err
    assert "--battery-range-kwh must be a number > 0" in err and len(err.strip().splitlines()) == 1


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_default_grid_gap_within_issue_bound(route, name):
    """Issue 30's check: ``socp validate-dp tests/data/dp_payload_line.toml --vehicle
    examples/vehicles/X.toml`` (ds 10 m, the default grid 81 x 81) within 1.5 %; the
    README's table has the figures. About 1 min each for the fuel cell and the plug-in."""
    from socp.apps.dp import compare

    out = compare(route, _bus(name), 10.0)
    assert out["ok"] and out["objective"]["key"] == CASES[name][0]
    assert -100 * GRID_TOL <= out["gap_percent"] < 100 * GAP_BOUND
    assert not out["dp"]["range_touched"]
