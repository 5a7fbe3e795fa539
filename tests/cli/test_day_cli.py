"""``socp day DAY.toml`` (issue 24): the table, the files, --json, --min-charger, a day the
battery cannot carry in one line, bad options before solving; ``socp run`` of a route file
with a charger writes charging.csv."""

import csv
import json

import pytest
from conftest import DATA, day_toml

from socp.cli import main

LINE = DATA / "charger_line.toml"


def _day_file(tmp_path, repeat=3, charger_kw=100.0):
    f = tmp_path / "day.toml"
    f.write_text(day_toml(repeat, charger_kw))
    return f


def test_socp_day_prints_a_row_per_trip_and_writes_its_files(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["day", str(_day_file(tmp_path)), "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "Day 'CLI day': 3 trips" in text and "exact re-check: clean" in text
    assert sum(line.strip().startswith(("1 ", "2 ", "3 ")) for line in text.splitlines()) == 3
    assert {p.name for p in out.iterdir()} == {"day.csv", "profile.csv", "charging.csv", "summary.json", "day.png"}
    rows = list(csv.DictReader((out / "day.csv").open()))
    assert len(rows) == 3 and float(rows[0]["layover_s"]) == 120.0 and float(rows[2]["layover_s"]) == 0.0
    for key in ("battery_energy_start_kwh", "battery_energy_end_kwh", "battery_energy_used_kwh",
                "layover_grid_energy_kwh", "layover_charged_energy_kwh", "energy_kwh_per_km", "driving_time_s"):
        assert key in rows[0]
    s = json.loads((out / "summary.json").read_text())
    for key in ("battery_energy_used_kwh", "charged_energy_kwh", "grid_energy_kwh", "battery_energy_lowest_kwh",
                "converged", "verified", "solve_time_s", "trips", "produced_by", "vehicle"):
        assert key in s
    assert len(s["trips"]) == 3 and s["verified"] and s["converged"]
    charging = list(csv.DictReader((out / "charging.csv").open()))
    assert len(charging) == 5  # three stop chargers, two layovers


def test_socp_day_json_and_the_smallest_charger(tmp_path, capsys):
    assert main(["day", str(_day_file(tmp_path)), "--out", str(tmp_path / "o"), "--json", "--no-plot",
                 "--min-charger", "--trip-time"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["min_charger_kw"] > 0 and s["charger_kw"] == s["min_charger_kw"] and s["min_charger_method"] == "convex"
    assert len(s["trips"]) == 3 and s["one_trip_solve_time_s"] > 0
    assert not (tmp_path / "o" / "day.png").exists()


def test_a_day_the_battery_cannot_carry_is_one_line(tmp_path, capsys):
    assert main(["day", str(_day_file(tmp_path, charger_kw=10.0)), "--charger-kw", "10", "--out",
                 str(tmp_path / "o"), "--no-plot"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("socp: error: day 'CLI day': the battery cannot carry the day") and "trip 1 of 3" in err
    assert "lacks" in err and "kWh" in err


@pytest.mark.parametrize("extra, message", [
    (["--charger-kw", "-1"], "--charger-kw must be a number >= 0"),
    (["--min-charger", "--charger-kw", "50"], "--min-charger finds the chargers' power"),
    (["--ds", "0"], "--ds must be a number > 0"),
])
def test_bad_options_before_solving(tmp_path, capsys, monkeypatch, extra, message):
    import socp.apps.day

    monkeypatch.setattr(socp.apps.day, "solve_day", lambda *a, **k: pytest.fail("solved"))
    assert main(["day", str(_day_file(tmp_path)), "--out", str(tmp_path / "o"), *extra]) == 1
    assert message in capsys.readouterr().err


def test_a_missing_day_file(tmp_path, capsys):
    assert main(["day", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o")]) == 1
    assert "day file not found" in capsys.readouterr().err


def test_socp_run_of_a_route_with_a_charger_writes_charging_csv(tmp_path, capsys):
    veh = tmp_path / "bus.toml"
    veh.write_text('powertrain = "battery-electric"\nbattery_energy_min_kwh = 0.5\nbattery_energy_max_kwh = 2.4\n'
                   'auxiliary_power_kw = 10.0\n')
    out = tmp_path / "run"
    assert main(["run", str(LINE), "--vehicle", str(veh), "--out", str(out), "--no-plot"]) == 0
    text = capsys.readouterr().out
    assert "Chargers: grid (kWh)" in text and "Chargers: battery (kWh)" in text
    rows = list(csv.DictReader((out / "charging.csv").open()))
    assert len(rows) == 1 and float(rows[0]["charger_kw"]) == 300.0 and float(rows[0]["charging_time_s"]) == 30.0
    assert 0 < float(rows[0]["grid_energy_kwh"]) <= 300.0 * 30.0 / 3600 * (1 + 1e-5)
    # a day into a run's folder replaces the run's files: one family
    assert main(["day", str(_day_file(tmp_path, repeat=2)), "--out", str(out), "--no-plot"]) == 0
    assert {p.name for p in out.iterdir()} == {"day.csv", "profile.csv", "charging.csv", "summary.json"}
