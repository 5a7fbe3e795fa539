"""Input files as people have them, at the command line: a spreadsheet's copy of a cycle
filters like the original, and every bad vehicle value names the file it came from."""

import json

import pytest
from conftest import DATA

from socp.model import bundled_cycles
from socp_process import socp

SHORT = DATA / "short_line.toml"


def test_a_spreadsheet_copy_filters_like_the_original(tmp_path):
    """Byte-order mark, CRLF, ';' and decimal commas, units in brackets: the same fuel."""
    original = bundled_cycles()["manhattan"]
    copy = tmp_path / "manhattan_excel.csv"
    text = original.read_text().replace("time_s,speed_kmh", "Time [s],Speed [km/h]")
    copy.write_bytes(b"\xef\xbb\xbf" + text.replace(",", ";").replace(".", ",").replace("\n", "\r\n").encode())
    fuels = []
    for cycle, out in ((original, "a"), (copy, "b")):
        r = socp("filter", cycle, "--json", "--no-plot", "--out", out, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        fuels.append(json.loads(r.stdout)["fuel_mj"])
    assert fuels[0] == fuels[1]


@pytest.mark.parametrize("command", [["run", SHORT], ["filter", "manhattan"], ["validate-dp"]])
def test_bad_vehicle_value_names_its_file(tmp_path, command):
    bus = tmp_path / "bus.toml"
    bus.write_text("battery_energy_min_kwh = 2.0\n")
    r = socp(*command, "--vehicle", bus, *(["--out", "o"] if command[0] != "validate-dp" else []), cwd=tmp_path)
    assert r.returncode == 1
    assert r.stderr == (f"socp: error: {bus}: battery energy window must satisfy 0 <= min < max, "
                        "got min 2 kWh, max 1.2 kWh\n")


def test_bad_vehicle_value_of_a_sweep_names_its_file_or_case(tmp_path):
    bus = tmp_path / "bus.toml"
    bus.write_text("mass_kg = -1\n")
    study = tmp_path / "study.toml"
    study.write_text(f'routes = ["{SHORT}"]\nds = 20.0\nvehicle = "bus.toml"\n[grid]\negu_power_max_kw = [180]\n')
    r = socp("sweep", study, "--out", "a", cwd=tmp_path)
    assert r.returncode == 1 and r.stderr == f"socp: error: {bus}: mass_kg must be > 0, got -1.0\n"
    study.write_text(f'routes = ["{SHORT}"]\nds = 20.0\n[vehicle]\nmass_kg = -1\n[grid]\negu_power_max_kw = [180]\n')
    r = socp("sweep", study, "--out", "b", cwd=tmp_path)
    assert r.returncode == 1 and r.stderr == f"socp: error: {study} [vehicle]: mass_kg must be > 0, got -1.0\n"
    study.write_text(f'routes = ["{SHORT}"]\nds = 20.0\n[grid]\nbattery_energy_max_kwh = [0.1]\n')
    r = socp("sweep", study, "--out", "c", "--quiet", cwd=tmp_path)
    assert r.returncode == 2
    row = (tmp_path / "c" / "results.csv").read_text().splitlines()[1]
    assert "sweep case battery_energy_max_kwh = 0.1: battery energy window" in row
