"""What happens at a stop (model/stops.py): the standing time and its battery energy, at
given segment times and as the affine form the assembly takes, and the verification's own
recomputation of the same from the route."""

import dataclasses

import numpy as np
import pytest
from conftest import DATA, TOL

import socp
from socp.core.verify import standing_drain_j
from socp.model import load_route, make_grid
from socp.model.physics import segment_times_s
from socp.model.stops import stop_events


@pytest.fixture(scope="module")
def timetable_grid():
    route = load_route(DATA / "short_line.toml")
    route = dataclasses.replace(route, dwell_s=np.array([10.0, 20.0, 15.0]), payload_kg=np.array([3000.0, 1500.0]),
                                timetable=True)
    return make_grid(route, 20.0)


def test_standing_is_the_dwell_and_on_a_timetable_the_unused_budget(timetable_grid):
    g = timetable_grid
    veh = socp.vehicle(powertrain="battery-electric", auxiliary_power_kw=12.0)
    events = stop_events(g, veh)
    assert events.waiting.tolist() == [1, 2] and not events.halt.any()
    assert events.payload_after_kg.tolist() == [3000.0, 1500.0, 0.0]
    dt = np.full(g.n_segments, 1.5)
    driving = g.interval_sums(dt)
    np.testing.assert_allclose(events.standing_s(dt), g.dwell_s + np.r_[0.0, g.budget_s - driving])
    # the affine form: its constant (the whole budget) less the times of the wait's segments
    for stop in events.waiting:
        segs = events.wait_segments(stop)
        assert np.all(g.interval[segs] == stop - 1)
        assert events.standing_s()[stop] - dt[segs].sum() == pytest.approx(events.standing_s(dt)[stop],
                                                                            rel=TOL["round_off"])
    np.testing.assert_allclose(events.battery_j(dt), veh.dwell_battery_power_w * events.standing_s(dt),
                               rtol=TOL["round_off"])


def test_without_a_timetable_the_bus_stands_for_its_dwell_only(timetable_grid):
    g = make_grid(dataclasses.replace(timetable_grid.route, timetable=False), 20.0)
    events = stop_events(g, socp.vehicle(auxiliary_power_kw=5.0))
    assert events.waiting.size == 0
    np.testing.assert_array_equal(events.standing_s(np.ones(g.n_segments)), g.dwell_s)
    # the filtered cycle keeps the timetable all the same when asked to
    assert stop_events(g, timetable=True).waiting.tolist() == [1, 2]


def test_the_verification_recomputes_the_same_drain_on_its_own(timetable_grid):
    g = timetable_grid
    veh = socp.vehicle(powertrain="plug-in-series", auxiliary_power_kw=12.0)
    v = np.where(g.is_stop, 0.0, 8.0)
    dt = segment_times_s(g, v)
    ours = stop_events(g, veh).battery_j(dt)
    theirs = standing_drain_j(g.route, veh, g.interval_sums(dt))
    np.testing.assert_allclose(theirs, ours, rtol=1e-15)
