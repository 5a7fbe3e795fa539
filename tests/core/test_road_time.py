"""The road's own minimum time (core/road_time.py) and the grids refined where a budget lies
between it and a grid's minimum (core/grid_budgets.py; issue 25, item 4).

Data: tests/data/hybrid_budget_refused_at_ds5/ is the reproducer of that name: at ds 5 m
interval 2 was refused ("budget 75.20 s, the minimum achievable time is 75.25 s") although
the road allows 74.2 s and ds 2, 1 and 0.5 m solve it. (Its grid minimum is 75.66 s since the
minimum-time kernel holds the traction limit at a segment's start node too.)
"""

import math

import numpy as np
import pytest

from conftest import DATA

import socp
from socp.core.reference import minimum_time_profile
from socp.core.road_time import earliest_passing_s, fastest_on_road, road_minimum_times_s
from socp.model import load_route, load_vehicle, make_grid, route_from_mapping

REFUSED = DATA / "hybrid_budget_refused_at_ds5"


def _route(length_m, kmh=200.0, load_kg=0.0, signals=None):
    stops = [{"position_m": 0.0, "load_kg": load_kg}, {"position_m": length_m, "max_time_s": 1e4}]
    return route_from_mapping({"name": "flat", "stops": stops, "speed_limit": {"position_m": [0.0], "kmh": [kmh]}})


def _bare_bus(**changes):
    """No drag (a vanishing frontal area), no rolling resistance, no battery loss: what is left
    has a closed form."""
    keys = dict(powertrain="battery-electric", frontal_area_m2=1e-9, rolling_resistance=0.0,
                battery_resistance_ohm=0.0, battery_power_max_kw=1e6, em_power_max_kw=1e6)
    keys.update(changes)
    return socp.vehicle(**keys)


def test_torque_limited_triangle_and_trapezoid_match_their_closed_forms():
    bus = _bare_bus()
    m = bus.effective_mass_kg + 2000.0  # the payload rides along
    a, d, length = bus.em_force_max_n / m, bus.decel_max_mps2, 500.0
    peak = math.sqrt(2 * a * length * d / (a + d))  # accelerate at a, brake at d, nothing else
    got = road_minimum_times_s(_route(length, load_kg=2000.0), bus)[0]
    assert got == pytest.approx(peak / a + peak / d, rel=1e-6)
    cap = 40 / 3.6  # the speed limit cuts the triangle: cruise between
    want = cap / (2 * a) + cap / (2 * d) + length / cap
    assert road_minimum_times_s(_route(length, kmh=40.0, load_kg=2000.0), bus)[0] == pytest.approx(want, rel=1e-6)


def test_power_limited_run_matches_its_closed_form():
    # F = P / v from (nearly) standstill, no resistance: v^3 = 3 P s / m, t(s) = 1.5 (m / 3P)^(1/3) s^(2/3)
    bus = _bare_bus(em_torque_max_nm=1e7, em_torque_min_nm=-1e7, em_power_max_kw=100.0, decel_max_mps2=math.inf)
    m, length = bus.effective_mass_kg, 800.0
    want = 1.5 * (m / (3 * 100e3)) ** (1 / 3) * length ** (2 / 3)
    route = _route(length)
    assert road_minimum_times_s(route, bus)[0] == pytest.approx(want, rel=1e-4)
    # a position inside the interval: the same profile's time there
    assert earliest_passing_s(route, bus, 300.0) == pytest.approx(1.5 * (m / 3e5) ** (1 / 3) * 300 ** (2 / 3), rel=1e-4)


def test_a_grade_the_bus_cannot_climb_is_infinite():
    route = route_from_mapping({"name": "wall", "stops": [{"position_m": 0.0}, {"position_m": 400.0, "max_time_s": 100.0}],
                                "speed_limit": {"position_m": [0.0], "kmh": [50.0]},
                                "grade": {"position_m": [0.0, 400.0], "percent": [40.0, 40.0]}})
    prof = fastest_on_road(route, socp.Vehicle(), 0)
    assert math.isinf(prof.time_s)


def test_every_grid_minimum_is_conservative_and_tends_to_the_roads():
    route, bus = load_route(REFUSED / "route.toml"), load_vehicle(REFUSED / "vehicle.toml")
    road = road_minimum_times_s(route, bus)
    assert road[1] == pytest.approx(74.20, abs=0.01)  # the campaign's independent integration
    previous = np.full(road.size, np.inf)
    for ds in (5.0, 2.0, 1.0, 0.5):
        grid_min = minimum_time_profile(make_grid(route, ds), bus)[1]
        assert np.all(grid_min >= road) and np.all(grid_min <= previous)
        previous = grid_min
    assert np.all(previous - road < 2e-3 * road)  # at 0.5 m within 0.2 %
    # the step's own error: ten times finer changes nothing that matters
    assert np.allclose(road_minimum_times_s(route, bus, step_m=0.005), road, rtol=1e-5)


def test_the_refused_budget_is_solved_on_a_refined_grid_and_said_so():
    route, bus = load_route(REFUSED / "route.toml"), load_vehicle(REFUSED / "vehicle.toml")
    res = socp.solve(route, bus, 5.0)
    assert res.ok, res.status
    assert any(n.startswith("interval 2 (441.2 m -> 1139.1 m) solved at ds 2.5 m: its budget 75.20 s is below the ds 5 m "
                            "grid's minimum time 75.66 s") for n in res.notes)
    fine = res.grid.ds_m[res.grid.interval == 1]
    assert np.all(fine < 2.6) and np.all(res.grid.ds_m[res.grid.interval != 1] > 4.9)  # only interval 2 refined
    assert res.summary()["interval_times_s"][1] <= 75.2 * (1 + 1e-5)


def test_a_refusal_states_the_road_or_names_the_grid_and_its_ds():
    route, bus = load_route(REFUSED / "route.toml"), load_vehicle(REFUSED / "vehicle.toml")
    from socp.core.reference import check_schedule

    with pytest.raises(socp.ScheduleError, match=r"budget 75.20 s, the minimum time on this grid \(ds 4.99 m\) is 75.66 s, "
                                               r"a grid's conservatism: the road allows 74.20 s .* a ds of 2.49 m there meets it"):
        check_schedule(make_grid(route, 5.0), bus)
    budgets = route.budget_s.copy()
    budgets[1] = 74.0
    with pytest.raises(socp.ScheduleError, match=r"budget 74.00 s, the minimum achievable time is 74.20 s \(on the road"):
        socp.solve(route.with_budgets(budgets), bus, 5.0)
