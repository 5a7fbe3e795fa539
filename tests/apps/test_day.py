"""A day of trips as one optimisation (issue 24, items 2-4): the joined route, the chaining of
the battery against the CVXPY peer's own (``bench/peer_cvxpy.py: PeerDay``, trips apart),
the energy balance, the smallest charger, and the properties DESIGN section 8 names."""

import dataclasses

import numpy as np
import pytest
from conftest import DATA, TOL, rel
from hypothesis import given, settings, strategies as st

import socp
from socp.apps.day import solve_day
from socp.assemble import build_scp_problem
from socp.core.conic import ConicSolver
from socp.core.reference import initial_reference
from socp.errors import InfeasibleError
from socp.model import InputError, load_route, make_grid
from socp.model.day import GRADE_STEP_M, Day, Trip, day_from_mapping, load_day

LINE = DATA / "charger_line.toml"  # 2.3 km, flat at both ends, a 300 kW charger at its middle stop
SMALL = {"powertrain": "battery-electric", "battery_energy_min_kwh": 0.5, "battery_energy_max_kwh": 2.4,
         "auxiliary_power_kw": 10.0}


def _day(repeat=3, layover_s=120.0, charger_kw=100.0, vehicle=SMALL, route=str(LINE), **extra) -> Day:
    trip = {"route": route, "layover_s": layover_s, "charger_kw": charger_kw, **extra}
    return day_from_mapping({"name": "test day", "ds": 10.0, "repeat": repeat, "vehicle": dict(vehicle),
                             "trips": [trip]}, base_dir=DATA)


def _without_stop_chargers(day: Day) -> Day:
    trips = [dataclasses.replace(t, route=dataclasses.replace(t.route, chargers=None)) for t in day.trips]
    return dataclasses.replace(day, trips=tuple(trips))


@pytest.fixture(scope="module")
def day_result():
    return solve_day(_day())


def test_the_trips_join_into_one_route():
    day = _day(repeat=3, layover_s=120.0, charger_kw=0.0)
    j = day.joined()
    r = j.route
    assert r.stop_positions_m.size == 3 * 3 + 1 and list(j.first_stop) == [0, 3, 6, 9]
    assert np.allclose(r.stop_positions_m, np.concatenate([[0, 700, 1500], 2300 + np.array([0, 700, 1500]),
                                                           4600 + np.array([0, 700, 1500, 2300])]))
    assert list(r.dwell_s[[3, 6]]) == [120.0, 120.0]  # last dwell 0 + layover + first dwell 0
    assert list(r.charger_w()[[2, 5, 8]]) == [300e3] * 3 and r.charger_w()[3] == 0  # no charger at the layover
    assert list(r.budget_s) == list(day.trips[0].route.budget_s) * 3
    # the layover's charger stands at the terminal; the trips keep their stop chargers
    r = _day(charger_kw=150.0).joined().route
    assert list(r.charger_w()[[3, 6]]) == [150e3, 150e3]
    # the joined grid is the trips' grids, node for node
    one, three = make_grid(day.trips[0].route, 10.0), make_grid(j.route, 10.0)
    assert three.n_nodes == 3 * (one.n_nodes - 1) + 1
    assert np.array_equal(three.v_max_mps[:one.n_nodes], one.v_max_mps)
    assert np.allclose(three.grades.mean_sin[one.n_segments:2 * one.n_segments], one.grades.mean_sin, atol=1e-15)


def test_a_grade_step_at_a_terminal_and_refused_trips():
    short = load_route(DATA / "short_line.toml")  # 0 % at its start, -1.5 % at its end
    r = Day(trips=(Trip(short, "a"), Trip(short, "b"))).joined().route
    at = np.flatnonzero(np.isclose(r.grade_positions_m, 1400.0 + GRADE_STEP_M, rtol=0, atol=1e-9))
    assert at.size == 1 and r.grade_percent[at[0]] == 0.0 and r.grade_at(np.array([1400.0]))[0] == -1.5
    with pytest.raises(InputError, match="mixes recorded cycles"):
        Day(trips=(Trip(short, "a"), Trip(dataclasses.replace(short, timetable=True), "b")))
    with pytest.raises(InputError, match="layover_s must be a number >= 0"):
        Trip(short, "a", layover_s=-1.0)
    with pytest.raises(InputError, match="give one of route"):
        day_from_mapping({"trips": [{"layover_s": 10.0}]})
    with pytest.raises(InputError, match="unknown key 'layover'"):
        day_from_mapping({"trips": [{"route": str(LINE), "layover": 10.0}]})


def test_a_route_with_signals_is_refused_in_one_line():
    root = DATA.parents[1]
    with pytest.raises(InputError, match="traffic signals cannot be a trip of a day"):
        _day(route=str(root / "examples" / "signal_line.toml"))


def test_the_peer_chains_the_day_the_same_way():
    """The day's convex problem at one reference against the peer's, whose trips are
    problems of their own chained by the battery (layover chargers, stop chargers, a common
    power)."""
    cvxpy_model = pytest.importorskip("peer_cvxpy")
    day = _day(repeat=2, layover_s=120.0, charger_kw=100.0)
    veh = day.vehicle
    for common in (False, True):
        joined = day.joined(common=common)
        grid = make_grid(joined.route, 10.0)
        v_ref = initial_reference(grid, veh)
        ours = ConicSolver(build_scp_problem(grid, veh, v_ref)).solve()
        assert ours.solved
        nodes = grid.stop_nodes[joined.first_stop]
        refs = [v_ref[nodes[i]:nodes[i + 1] + 1] for i in range(day.n_trips)]
        theirs, _ = cvxpy_model.PeerDay(day, veh, 10.0, refs, common_power=common).solve()
        assert rel(ours.objective, theirs) < TOL["fuel_vs_cvxpy"], common


def test_a_day_chains_the_battery_and_its_energy_balance_closes(day_result):
    dr = day_result
    assert dr.ok, dr.result.status
    s = dr.summary()
    trips = s["trips"]
    assert len(trips) == 3
    for a, b in zip(trips, trips[1:]):
        assert b["battery_energy_start_kwh"] == a["battery_energy_end_kwh"]
    assert trips[0]["battery_energy_start_kwh"] == pytest.approx(2.4, abs=1e-9)
    assert trips[-1]["battery_energy_end_kwh"] == s["battery_energy_end_kwh"]
    assert s["battery_energy_end_kwh"] >= 0.5 - 1e-6
    used = s["battery_energy_start_kwh"] - s["battery_energy_end_kwh"] + s["charged_energy_kwh"]
    assert abs(s["battery_energy_used_kwh"] - used) < 1e-9
    assert abs(sum(t["battery_energy_used_kwh"] for t in trips) - s["battery_energy_used_kwh"]) < 1e-9
    for t in trips[:-1]:  # grid energy at each layover charger at most its power times its charging time
        assert 0 <= t["layover_grid_energy_kwh"] <= 100.0 * 120.0 / 3600 * (1 + TOL["verification"])
    assert trips[-1]["layover_s"] == 0 and trips[-1]["layover_grid_energy_kwh"] == 0
    assert s["battery_energy_lowest_kwh"] >= 0.5 - 1e-6
    assert s["converged"] and s["verified"]


def test_the_trips_forces_screen_the_days_first_solve(day_result):
    # from its trips driven alone the day's first solve already leaves out the limit rows far
    # from binding (their forces screen it, as a coarser level's do): fewer rows than the
    # full problem, the same optimum as the day started from the trips' speeds alone
    from socp.apps.day import _solve_joined, trip_reference

    day = _day()
    start, _, _, notes = trip_reference(day, day.joined(), day.vehicle, 10.0, 1e-3, 30)
    assert start is not None and start.forces_n is not None and not notes
    grid = make_grid(day.joined().route, 10.0)
    assert start.forces_n[0].shape == (grid.n_segments,)
    full = build_scp_problem(grid, day.vehicle, start.v_ref_mps).m
    first = day_result.result.history[0]
    assert first.rows < 0.8 * full, (first.rows, full)
    speeds_only = _solve_joined(day, day.joined(), day.vehicle, 10.0, eps_mps=1e-3, max_iterations=30,
                                start=dataclasses.replace(start, forces_n=None))
    assert speeds_only.history[0].rows == full
    used = [r.summary(reference=False)["battery_energy_used_kwh"] for r in (day_result.result, speeds_only)]
    assert rel(used[0], used[1]) < 1e-6, used
    assert np.max(np.abs(day_result.result.speed_mps - speeds_only.speed_mps)) < 1e-2


def test_a_day_the_battery_cannot_carry_names_the_trip():
    day = _without_stop_chargers(_day(repeat=3, charger_kw=0.0, vehicle={**SMALL, "battery_energy_max_kwh": 4.0}))
    with pytest.raises(InfeasibleError, match=r"day 'test day': the battery cannot carry the day: even driving for "
                                              r"the least energy it reaches its floor in trip 2 of 3 \('.*'\) at \d+ m of "
                                              r"that trip and lacks \d+\.\d\d kWh by the day's end") as info:
        solve_day(day)
    assert "\n" not in str(info.value)


def test_the_smallest_charger_within_one_percent():
    """At 1.03x the smallest common power the day verifies; at 0.97x it is refused."""
    day = _day(repeat=3, layover_s=120.0, charger_kw=100.0)  # every charger: the layovers' and the stops'
    dr = solve_day(day, min_charger=True)
    assert dr.ok and dr.min_charger_method == "convex"
    p_kw = dr.min_charger_w / 1e3
    assert dr.charger_w == dr.min_charger_w  # the day is driven at it (the power a variable: an interior)
    assert solve_day(day, charger_kw=1.03 * p_kw).ok
    with pytest.raises(InfeasibleError, match="cannot carry the day"):
        solve_day(day, charger_kw=0.97 * p_kw)
    s = dr.summary()
    assert s["min_charger_kw"] == pytest.approx(p_kw) and "min_charger_kw" in s
    # the chargers at that power are what the day needs: the battery reaches its floor
    assert s["battery_energy_lowest_kwh"] == pytest.approx(0.5, abs=1e-3)


def _day_against_trips(repeat: int, layover_s: float) -> None:
    big = {**SMALL, "battery_energy_max_kwh": 60.0}
    day = _without_stop_chargers(_day(repeat=repeat, layover_s=layover_s, charger_kw=0.0, vehicle=big))
    dr = solve_day(day, reference_trips=False)
    assert dr.ok
    veh = day.vehicle
    alone = socp.solve(day.trips[0].route, veh, 10.0).summary(reference=False)["battery_energy_used_kwh"]
    drain = veh.dwell_battery_power_w * layover_s * (repeat - 1) / 3.6e6
    assert dr.summary()["battery_energy_used_kwh"] == pytest.approx(repeat * alone + drain, rel=1e-6)


def test_a_day_whose_battery_never_binds_is_its_trips_alone_plus_the_layovers():
    _day_against_trips(3, 300.0)


def _stronger_charger_never_worse(power_kw: float, factor: float) -> None:
    """A day feasible at ``power_kw`` at every charger stays feasible at ``factor`` times it."""
    day = _day(repeat=3, layover_s=120.0, charger_kw=100.0)  # feasible from about 104 kW at every charger
    ok = []
    for p in (power_kw, factor * power_kw):
        try:
            ok.append(solve_day(day, charger_kw=p).ok)
        except InfeasibleError:
            ok.append(False)
    assert ok[1] or not ok[0]


@settings(max_examples=2, deadline=None)
@given(st.floats(min_value=60.0, max_value=400.0))
def test_a_stronger_charger_never_makes_a_feasible_day_infeasible(power_kw):
    _stronger_charger_never_worse(power_kw, 1.5)


@pytest.mark.slow
@settings(max_examples=12, deadline=None)
@given(st.floats(min_value=40.0, max_value=600.0), st.floats(min_value=1.01, max_value=3.0))
def test_a_stronger_charger_never_makes_a_feasible_day_infeasible_many(power_kw, factor):
    _stronger_charger_never_worse(power_kw, factor)


@pytest.mark.slow
@settings(max_examples=8, deadline=None)
@given(st.integers(min_value=2, max_value=4), st.floats(min_value=0.0, max_value=900.0))
def test_a_day_whose_battery_never_binds_many(repeat, layover_s):
    _day_against_trips(repeat, layover_s)


def test_a_hybrids_day_is_charge_sustaining_over_the_day():
    day = _day(repeat=2, vehicle={"powertrain": "series-hybrid"})
    dr = solve_day(day)
    assert dr.ok
    s = dr.summary()
    assert s["battery_energy_end_kwh"] == pytest.approx(s["battery_energy_start_kwh"], abs=1e-6)
    assert s["charged_energy_kwh"] == 0 and any("takes no grid energy" in n for n in s["notes"])


def test_a_day_file_and_a_recorded_cycle_as_a_trip(tmp_path):
    f = tmp_path / "day.toml"
    f.write_text('name = "cycles"\nds = 20.0\nrepeat = 2\n[vehicle]\nfile = "bus.toml"\nbattery_scale = 0.5\n'
                 '[[trips]]\ncycle = "manhattan"\nlayover_s = 300.0\n[trips.filter]\nspeed_margin_kmh = 6.0\n')
    (tmp_path / "bus.toml").write_text('powertrain = "battery-electric"\n')
    day = load_day(f)
    assert day.n_trips == 2 and day.vehicle.battery_scale == 0.5 and day.trips[0].route.timetable
    dr = solve_day(day)
    assert dr.ok
    assert dr.joined.route.keeps_timetable
