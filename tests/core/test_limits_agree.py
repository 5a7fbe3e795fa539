"""The drivability check and the exact re-check agree at a limit (issue 25, item 2).

An optimum lies on its limits. Before, the drivability check (core/evaluate.py) held the
segment-mean wheel force at the faster node against ``wheel_power_max_w / v`` (EM power and
the sources in one figure, its auxiliary share ``P_aux`` instead of ``P_aux dt / ds``), a
stricter EM power limit than the exact one at each node (the node force differs from the
mean by the drag's and the grade's change along the segment): on the reproducers below the
exact re-check passed and the drivability check refused ("EGU + battery power limit: the
profile demands 14.2 kN, the vehicle can give 14.2 kN", a battery-electric bus), and the
status line read "FAILED: all checks pass".

Data: tests/data/bev_not_verified_at_battery_limit{,_2}/ are the reproducers of that name.
"""

import numpy as np
import pytest

from conftest import DATA, TOL

from socp.core.evaluate import Evaluation, evaluate_profile
from socp.core.verify import Verification, verify
from socp.io.report import recheck_words
from socp.model import Vehicle, load_route, load_vehicle, make_grid

import socp


def _solve(name, ds):
    folder = DATA / name
    route, vehicle = load_route(folder / "route.toml"), load_vehicle(folder / "vehicle.toml")
    return socp.solve(route, vehicle, ds), route, vehicle


def _node_em_power_w(route, vehicle, grid, v):
    """The EM power at every segment end node, recomputed from the route (its grade there,
    the payload on board), brakes off: inertia + road + drag at the node's own speed."""
    z = v * v
    s = grid.positions_m
    payload = route.payload_kg[grid.interval]
    m, m_eff = vehicle.mass_kg + payload, vehicle.effective_mass_kg + payload
    drag = 0.5 * vehicle.air_density_kgm3 * vehicle.drag_coefficient * vehicle.frontal_area_m2
    inertia = m_eff * np.diff(z) / (2 * grid.ds_m)
    out = []
    for node in (0, 1):
        k = np.arange(grid.n_segments) + node
        alpha = np.arctan(route.grade_at(s[k]) / 100)
        road = m * vehicle.gravity_mps2 * (vehicle.rolling_resistance * np.cos(alpha) + np.sin(alpha))
        out.append((inertia + road + drag * z[k]) * v[k])
    return np.maximum(*out)


@pytest.mark.parametrize("name, ds", [("bev_not_verified_at_battery_limit", 20.0),
                                      ("bev_not_verified_at_battery_limit_2", 5.0)])
def test_an_optimum_on_its_em_power_limit_is_verified(name, ds):
    res, route, vehicle = _solve(name, ds)
    assert res.ok, (res.status, res.optimum.reason)
    assert "FAILED" not in recheck_words(res.optimum)
    # the reference column too: the minimum-time kernel holds the traction limit at both nodes
    # of a segment (on _2 it exceeded the EM torque at the start node off a stop by 0.2 %)
    assert res.reference.drivable, res.reference.reason
    # it does lie on the limit: the EM power at some node, recomputed here, is the rating
    power = _node_em_power_w(route, vehicle, res.grid, res.speed_mps)
    assert np.max(power) == pytest.approx(vehicle.em_power_max_w, rel=1e-4)
    assert np.max(power) <= vehicle.em_power_max_w * (1 + TOL["verification"])


def test_a_profile_past_the_limit_is_refused_by_both_checks_in_the_buses_words():
    res, route, vehicle = _solve("bev_not_verified_at_battery_limit", 20.0)
    grid, v = res.grid, res.speed_mps.copy()
    power = _node_em_power_w(route, vehicle, grid, v)
    k = int(np.argmax(power))
    v[k + 1] *= 1.01  # 1 % faster at the end of the segment on the limit: more force, more power
    ev = evaluate_profile(grid, vehicle, v)
    assert not ev.drivable and ev.reason.startswith("EM ") and "EGU" not in ev.reason
    # the exact re-check of the same profile, brakes off, fails too, on the same limit
    check = verify(grid, vehicle, v, ev_forces := _traction(grid, vehicle, v), np.zeros(grid.n_segments),
                   ev_forces / vehicle.em_efficiency, vehicle.battery_start_j)
    assert any(c.name.startswith("EM ") for c in check.failed())


def _traction(grid, vehicle, v):
    from socp.model.physics import traction_force_n

    return traction_force_n(vehicle, grid, v * v)


@pytest.mark.parametrize("powertrain, words", [("battery-electric", "battery power limit"),
                                               ("series-hybrid", "EGU + battery power limit"),
                                               ("fuel-cell", "fuel-cell system + battery power limit")])
def test_a_source_limit_is_named_in_the_buses_words(short_route, powertrain, words):
    # sources much weaker than the EM: the acceleration the EM can give, the sources cannot feed
    # (brakes unbounded: the profile below stops at once)
    generator = {"egu_power_max_w": 20e3} if powertrain != "battery-electric" else {}
    vehicle = socp.vehicle(powertrain=powertrain).replace(battery_power_max_w=20e3, em_power_max_w=250e3,
                                                          decel_max_mps2=np.inf, **generator)
    grid = make_grid(short_route, 10.0)
    stop_s = grid.s_m[grid.stop_nodes]
    off = grid.s_m - stop_s[np.searchsorted(stop_s, grid.s_m, side="right") - 1]
    v = np.minimum(grid.v_max_mps, np.sqrt(2 * 0.5 * off))  # 0.5 m/s^2 off each stop: the EM can, the sources cannot
    ev = evaluate_profile(grid, vehicle, v)
    assert not ev.drivable and ev.reason.startswith(words), ev.reason
    if powertrain == "battery-electric":
        assert "EGU" not in ev.reason


def test_the_status_line_never_reads_failed_over_passing_checks():
    passing = Verification(checks=[], fuel_j=0.0, time_s=np.zeros(1))
    refused = Evaluation(v_mps=np.zeros(2), drivable=False, reason="EM power limit: ...", verification=passing)
    words = recheck_words(refused)
    assert "FAILED" not in words and "not drivable" in words
