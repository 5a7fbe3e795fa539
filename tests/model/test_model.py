import math

import numpy as np
import pytest

from socp.model import InputError, Vehicle, builtin_route, load_route, load_vehicle, make_grid, route_from_mapping


def _mapping(**over):
    data = {
        "name": "x",
        "stops": [{"position_m": 0.0}, {"position_m": 640.0, "dwell_s": 8.0, "max_time_s": 80.0}],
        "speed_limit": {"position_m": [0.0, 300.0], "kmh": [50.0, 30.0]},
        "grade": {"position_m": [0.0, 640.0], "percent": [0.0, 2.0]},
    }
    data.update(over)
    return data


def test_issue_schema_parses():
    r = route_from_mapping(_mapping())
    assert r.n_intervals == 1 and r.length_m == 640.0
    assert np.allclose(r.speed_limit_mps, [50 / 3.6, 30 / 3.6])
    assert r.dwell_s.tolist() == [0.0, 8.0] and r.budget_s.tolist() == [80.0]
    assert r.grade_at(np.array([320.0]))[0] == pytest.approx(1.0)


def test_builtin_line_shape():
    r = builtin_route()
    assert r.stop_positions_m.size == 28
    gaps = np.diff(r.stop_positions_m)
    assert gaps.min() >= 400 and gaps.max() <= 1200
    assert np.unique(r.speed_limit_mps).size >= 3  # a staircase
    assert np.abs(r.grade_percent).max() > 0


@pytest.mark.parametrize("ds", [10.0, 7.0, 3.3])
def test_grid_puts_stops_on_nodes_and_limits_are_conservative(ds):
    r = builtin_route()
    g = make_grid(r, ds)
    assert np.allclose(g.s_m[g.stop_nodes], r.stop_positions_m - r.stop_positions_m[0])
    assert g.ds_m.max() <= ds + 1e-9
    # every node limit is at most v_max anywhere on its adjacent segments
    fine = np.linspace(0, g.length_m, 200001)
    seg = np.clip(np.searchsorted(g.s_m, fine, side="right") - 1, 0, g.n_segments - 1)
    lim = r.speed_limit_at(fine)
    seg_min = np.full(g.n_segments, np.inf)
    np.minimum.at(seg_min, seg, lim)
    moving = ~g.is_stop
    for k in np.flatnonzero(moving)[:: max(1, g.n_nodes // 500)]:
        assert g.v_max_mps[k] <= min(seg_min[k - 1], seg_min[k]) + 1e-12


def test_short_interval_gets_two_segments():
    r = route_from_mapping(_mapping(stops=[{"position_m": 0.0}, {"position_m": 5.0, "max_time_s": 30.0}]))
    g = make_grid(r, 10.0)
    assert g.n_segments == 2 and not g.is_stop[1]


@pytest.mark.parametrize(
    "change, message",
    [
        ({"stops": [{"position_m": 0.0}]}, "at least two"),
        ({"stops": [{"position_m": 0.0}, {"position_m": 100.0}]}, "max_time_s"),
        ({"stops": [{"position_m": 0.0}, {"position_m": -5.0, "max_time_s": 9.0}]}, "must increase"),
        ({"stops": [{"position_m": 0.0}, {"postion_m": 5.0, "max_time_s": 9.0}]}, "did you mean 'position_m'"),
        ({"speed_limt": {"position_m": [0.0], "kmh": [50.0]}}, "did you mean 'speed_limit'"),
        ({"speed_limit": {"position_m": [0.0, 10.0], "kmh": [50.0]}}, "as many positions"),
        ({"speed_limit": {"position_m": [0.0], "kmh": [0.0]}}, "must be > 0"),
        ({"stops": [{"position_m": 0.0}, {"position_m": 640.0, "max_time_s": "fast"}]}, "must be a number"),
        ({"stops": [{"position_m": 0.0}, {"position_m": 640.0, "max_time_s": -1.0}]}, "budget of interval 1 \\(0 m -> 640 m\\)"),
    ],
)
def test_bad_route_data_names_the_field(change, message):
    with pytest.raises(InputError, match=message):
        route_from_mapping(_mapping(**change))


def test_vmin_above_vmax_is_an_error():
    data = _mapping(speed_min={"position_m": [0.0], "kmh": [40.0]})
    with pytest.raises(InputError, match="minimum speed 40 km/h exceeds the speed limit 30 km/h"):
        make_grid(route_from_mapping(data), 10.0)


def test_route_file_errors(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_route(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x\n")
    with pytest.raises(InputError, match="bad.toml: not valid TOML"):
        load_route(bad)


def test_vehicle_defaults_and_validation(tmp_path):
    v = Vehicle()
    assert v.mass_kg == 15000 and v.battery_energy_max_j == pytest.approx(1.2 * 3.6e6)
    assert v.em_force_max_n == pytest.approx(2000 * 4.7 / 0.509)
    with pytest.raises(InputError, match="mass_kg must be > 0"):
        Vehicle(mass_kg=-1.0)
    with pytest.raises(InputError, match="battery energy window"):
        Vehicle(battery_energy_min_j=2e6, battery_energy_max_j=1e6)
    with pytest.raises(InputError, match="em_efficiency"):
        Vehicle(em_efficiency=1.2)
    f = tmp_path / "bus.toml"
    f.write_text("mass_kg = 12000\nbattery_energy_max_kwh = 2.4\negu_power_max_kw = 120\ndecel_max_mps2 = inf\n")
    w = load_vehicle(f)
    assert w.mass_kg == 12000 and w.battery_energy_max_j == pytest.approx(2.4 * 3.6e6)
    assert w.egu_power_max_w == pytest.approx(120e3) and math.isinf(w.decel_max_mps2)
    f.write_text("battery_energy_max_kw = 2.4\n")
    with pytest.raises(InputError, match="did you mean 'battery_energy_max_kwh'"):
        load_vehicle(f)
