"""Every electrified bus of the topology: battery-electric, fuel-cell and plug-in, with
auxiliary load and passengers (issue 17). Each is checked against an independent CVXPY
formulation (bench/peer_cvxpy.py), by the exact re-check and by the backward simulation."""

from pathlib import Path

import numpy as np
import pytest
from conftest import DATA, TOL, rel
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import socp
from socp.apps.filtering import filter_cycles
from socp.assemble import build_scp_problem
from socp.core.conic import ConicSolver
from socp.core.reference import initial_reference
from socp.errors import InfeasibleError
from socp.model import InputError, load_route, make_grid, resolve_cycle, route_from_mapping, vehicle_from_mapping

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "vehicles"
VEHICLE_FILES = ["series_hybrid_bus", "battery_electric_bus", "fuel_cell_bus", "plug_in_bus"]
cvxpy_model = pytest.importorskip("peer_cvxpy")


def _loaded_route(payload=(3000.0, 1500.0)):
    """The short test line with passengers on board and dwell at its stops."""
    route = load_route(DATA / "short_line.toml")
    return route.__class__(**{**route.__dict__, "payload_kg": np.array(payload),
                              "dwell_s": np.array([10.0, 20.0, 15.0])})


@pytest.mark.parametrize("name", VEHICLE_FILES)
def test_example_vehicles_on_the_builtin_line_and_braunschweig(name):
    veh = socp.load_vehicle(EXAMPLES / f"{name}.toml")
    result = socp.solve(socp.builtin_route(), veh)
    assert result.ok, result.status
    fr = filter_cycles([resolve_cycle("braunschweig")], veh)
    assert fr.result.ok and fr.filtered_report.followable
    s = result.summary()
    for key in ("battery_energy_used_kwh", "energy_kwh_per_km", "auxiliary_energy_kwh", "regenerated_energy_kwh"):
        assert np.isfinite(s[key])
    assert ("fuel_mj" in s) == veh.has_generator
    assert ("hydrogen_kg" in s) == (veh.powertrain == "fuel-cell")
    assert ("cost_eur" in s) == (veh.powertrain == "plug-in-series")


@pytest.mark.parametrize("powertrain", ["battery-electric", "fuel-cell", "plug-in-series", "series-hybrid"])
def test_same_convex_problem_as_independent_cvxpy_formulation(powertrain):
    """One SCP iteration's convex problem, with auxiliary load, dwell and payload: the
    project's hand assembly and the CVXPY peer reach the same optimum."""
    veh = socp.vehicle(powertrain=powertrain, auxiliary_power_kw=12.0)
    grid = make_grid(_loaded_route(), 10.0)
    v_ref = initial_reference(grid, veh)
    ours = ConicSolver(build_scp_problem(grid, veh, v_ref)).solve()
    assert ours.solved
    theirs, _ = cvxpy_model.solve(grid, veh, v_ref)
    assert rel(ours.objective, theirs) < TOL["fuel_vs_cvxpy"]


def test_payload_and_auxiliary_load_are_verified_on_the_route():
    veh = socp.vehicle(powertrain="battery-electric", auxiliary_power_kw=15.0)
    result = socp.solve(_loaded_route(), veh, ds=10.0)
    assert result.ok
    s = result.summary()
    # the auxiliary load over the driving time and every dwell, from the result's own times
    assert s["auxiliary_energy_kwh"] == pytest.approx(15.0 * (s["driving_time_s"] + 45.0) / 3600, rel=1e-9)
    assert s["battery_energy_used_kwh"] > s["auxiliary_energy_kwh"]


def test_a_pack_that_cannot_complete_the_route_says_where_and_how_much():
    veh = socp.vehicle(powertrain="battery-electric", battery_energy_min_kwh=2, battery_energy_max_kwh=12,
                       auxiliary_power_kw=10)
    with pytest.raises(InfeasibleError, match=r"reaches its floor at \d+ m and lacks \d+\.\d\d kWh"):
        socp.solve(socp.builtin_route(), veh)


@pytest.mark.parametrize("data, key", [
    ({"powertrain": "battery-electric", "egu_power_max_kw": 100.0}, "egu_power_max_kw"),
    ({"powertrain": "battery-electric", "battery_energy_start_kwh": 400.0}, "battery_energy_start_kwh"),
    ({"battery_energy_start_kwh": 1.0}, "battery_energy_start_kwh"),
    ({"powertrain": "diesel-electric"}, "powertrain"),
])
def test_bad_combinations_are_one_line_errors_naming_the_key(data, key):
    with pytest.raises(InputError, match=key) as exc:
        vehicle_from_mapping(data, where="bus.toml")
    assert "\n" not in str(exc.value) and str(exc.value).startswith("bus.toml:")


def test_negative_payload_names_the_stop():
    data = {"stops": [{"position_m": 0.0, "load_kg": -10.0}, {"position_m": 500.0, "max_time_s": 60.0}],
            "speed_limit": {"position_m": [0.0], "kmh": [50.0]}}
    with pytest.raises(InputError, match="load_kg of stop 1"):
        route_from_mapping(data)


def test_hybrid_without_new_keys_is_the_paper_bus():
    assert socp.vehicle() == socp.Vehicle() and socp.Vehicle().powertrain == "series-hybrid"


def _bev_used(aux_kw=0.0, payload=(0.0, 0.0), start_kwh=None):
    keys = {"powertrain": "battery-electric", "auxiliary_power_kw": aux_kw}
    if start_kwh is not None:
        keys["battery_energy_start_kwh"] = start_kwh
    result = socp.solve(_loaded_route(payload), socp.vehicle(**keys), ds=20.0)
    assert result.ok
    return result.summary()["battery_energy_used_kwh"]


# the SCP stops at eq. (25) within eps: energies of two optima agree to about this much
SCP_ENERGY_RTOL = 1e-4


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(0.0, 20.0), st.floats(0.5, 10.0))
def test_more_auxiliary_load_never_uses_less_energy(aux, more):
    assert _bev_used(aux + more) >= _bev_used(aux) * (1 - SCP_ENERGY_RTOL)


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(0.0, 4000.0), st.floats(200.0, 3000.0))
def test_more_payload_never_uses_less_energy(load, more):
    assert _bev_used(payload=(load + more, load)) >= _bev_used(payload=(load, load)) * (1 - SCP_ENERGY_RTOL)


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(100.0, 300.0), st.floats(1.0, 15.0))
def test_a_larger_start_charge_does_not_change_the_energy_used(start, more):
    """Losses do not depend on the state of charge in this model, so where the floor does
    not bind the optimum uses the same energy from any start charge."""
    assert rel(_bev_used(start_kwh=start + more), _bev_used(start_kwh=start)) < SCP_ENERGY_RTOL


@pytest.mark.parametrize("powertrain", ["battery-electric", "fuel-cell", "plug-in-series", "series-hybrid"])
def test_on_a_timetable_the_waits_drain_the_battery_as_the_cvxpy_peer_counts_them(powertrain):
    """A recorded cycle's route keeps its timetable: the bus stands at each stop (the last
    one too) for what the interval before leaves of its budget, auxiliaries on. One convex
    problem of the hand assembly and of the CVXPY peer agree with it, and the filtered
    cycle's auxiliary energy is the load over its whole duration."""
    from socp.model import cycles_to_route

    veh = socp.vehicle(powertrain=powertrain, auxiliary_power_kw=12.0)
    cr = cycles_to_route([resolve_cycle("manhattan")])
    assert cr.route.keeps_timetable
    grid = make_grid(cr.route, 10.0)
    v_ref = cr.reference_on(grid)
    ours = ConicSolver(build_scp_problem(grid, veh, v_ref)).solve()
    assert ours.solved
    theirs, _ = cvxpy_model.solve(grid, veh, v_ref)
    assert rel(ours.objective, theirs) < TOL["fuel_vs_cvxpy"]
    fr = filter_cycles([resolve_cycle("manhattan")], veh)
    assert fr.result.ok and fr.filtered_report.followable
    s = fr.summary()
    assert s["auxiliary_energy_kwh"] == pytest.approx(12.0 * s["total_time_s"] / 3600, rel=1e-9)
    assert s["total_time_s"] == pytest.approx(sum(grid.budget_s) + sum(grid.dwell_s), rel=1e-9)
