"""The reported power split books no energy nowhere: every battery-loss cone is tight
(core/tight_split.py) and the reported figures close an exact energy balance. Clarabel's
own split of the re-drive leaves cones slack at braking segments on the battery's charging
limit (the built-in line: 32 Wh at 6 segments, bench/results/cone_slack.txt)."""

import numpy as np
import pytest
from conftest import DATA

import socp
from socp.core import evaluate, stops
from socp.core.verify import verify
from socp.model.physics import mean_road_force_n, segment_times_s
from socp.model.units import KWH_J


def _clarabel_split(result):
    """The reported profile re-driven with Clarabel's split as it lands (no tightening)."""
    return evaluate.evaluate_profile(result.grid, result.vehicle, result.optimum.v_mps, tighten=False)


def _balances(result):
    """(electric, wheel) energy balances of the reported result, J, and the throughput they
    are judged against: sources = EM demand + auxiliary + battery loss; EM wheel energy =
    drag + road + braking (the kinetic energy starts and ends at rest)."""
    grid, veh, ev = result.grid, result.vehicle, result.optimum
    v, ds = ev.v_mps, grid.ds_m
    s = result.summary(reference=False)
    eta = veh.em_efficiency
    loss = veh.battery_resistance_ohm * np.maximum(v[:-1], v[1:]) * ev.f_b_n**2 / veh.battery_voltage_v**2
    aux = veh.auxiliary_power_w * segment_times_s(grid, v)
    demand = np.maximum(eta * ev.f_m_n, ev.f_m_n / eta)
    supply = stops.accounting(grid, veh).supply_n(ev.f_g_n, ev.own)  # F_G and a fuel cell's own
    electric = np.sum((supply + ev.f_b_n - demand - loss) * ds) - np.sum(aux)
    grades = grid.route.grade_over(grid.positions_m)
    road = mean_road_force_n(veh, grades, veh.mass_kg + grid.route.payload_kg[grid.interval])
    wheel = np.sum(ev.f_m_n * ds) - KWH_J * (s["drag_energy_kwh"] + s["braking_energy_kwh"]) - np.sum(road * ds)
    return electric, wheel, np.sum(np.abs(demand) * ds)


def test_builtin_line_reported_split_is_tight_and_balanced(builtin_result):
    res = builtin_result
    assert res.ok
    ver = res.optimum.verification
    tight = next(c for c in ver.checks if c.name.startswith("power balance tight"))
    assert tight.ok and tight.violation <= tight.tolerance
    electric, wheel, scale = _balances(res)
    assert abs(electric) <= 1e-6 * scale, electric / 3.6e3
    assert abs(wheel) <= 1e-6 * scale, wheel / 3.6e3


def test_clarabel_split_is_slack_and_rejected_with_same_fuel_and_battery(builtin_result):
    """What the re-drive reported before: Clarabel's split, cones slack by kilonewtons at
    braking segments; the exact re-check rejects it, and the tightened split differs from it
    only in F_M (friction takes the phantom loss: braking up by slack / eta)."""
    res = builtin_result
    raw = _clarabel_split(res)
    assert not raw.verification.ok
    assert [c.name for c in raw.verification.failed()] == ["power balance tight (no energy booked nowhere)"]
    slack = raw.verification.balance_slack_n
    assert slack.max() > 1e3  # N: real, not round-off
    ev = res.optimum
    assert np.array_equal(raw.f_b_n, ev.f_b_n) and np.array_equal(raw.f_g_n, ev.f_g_n)
    assert raw.verification.fuel_j == ev.verification.fuel_j
    assert np.array_equal(raw.battery_j, ev.battery_j)
    grid, veh = res.grid, res.vehicle
    braking_gain = np.sum((ev.f_m_n - raw.f_m_n) * grid.ds_m)
    # on a regenerating segment demand = eta F_M: the slack moves to F_M as slack / eta
    assert braking_gain == pytest.approx(np.sum(np.maximum(slack, 0) * grid.ds_m) / veh.em_efficiency, rel=1e-6)
    # every slack segment brakes at the battery's charging limit
    at = slack > 1.0
    v_fast = np.maximum(ev.v_mps[:-1], ev.v_mps[1:])
    assert np.allclose(ev.f_b_n[at] * v_fast[at], veh.battery_power_min_w, rtol=1e-8)
    assert np.all(ev.f_m_n[at] < 0)
    # the re-check of the reported split from its parts passes, tightness included
    assert verify(grid, veh, ev.v_mps, ev.f_m_n, ev.f_g_n, ev.f_b_n, float(ev.battery_j[0]), ev.own).ok


@pytest.mark.parametrize("name", ["series_hybrid_bus", "battery_electric_bus", "fuel_cell_bus", "plug_in_bus"])
def test_every_powertrain_tight_and_balanced_on_the_short_line(name):
    from pathlib import Path
    veh = socp.load_vehicle(Path(__file__).resolve().parents[2] / "examples" / "vehicles" / f"{name}.toml")
    res = socp.solve(socp.load_route(DATA / "short_line.toml"), veh, ds=10.0)
    assert res.ok, res.status
    electric, wheel, scale = _balances(res)
    assert abs(electric) <= 1e-6 * scale
    assert abs(wheel) <= 1e-6 * scale
    assert res.optimum.verification.balance_slack_n.max() * np.max(res.optimum.v_mps) <= 2.0  # W
