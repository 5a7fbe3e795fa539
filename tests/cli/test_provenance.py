"""summary.json says what produced it, and --vehicle summary.json solves that vehicle again."""

import hashlib
import json
from importlib import metadata

from conftest import DATA, rel

import socp
from socp_process import socp as run_socp

SHORT = DATA / "short_line.toml"


def _sha256(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_run_summary_records_and_reruns_its_vehicle(tmp_path):
    bus = tmp_path / "bus.toml"
    bus.write_text("mass_kg = 12000\negu_power_max_kw = 150\ndecel_max_mps2 = inf\nbattery_scale = 2\n")
    args = ["run", SHORT, "--ds", "20", "--no-plot", "--out", "a", "--vehicle", bus]
    r = run_socp(*args, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "a" / "summary.json").read_text())
    made = s["produced_by"]
    assert made["socp"] == socp.__version__ and made["clarabel"] == metadata.version("clarabel")
    assert made["command"] == "socp " + " ".join(map(str, args)) and made["cwd"] == str(tmp_path)
    assert made["route"] == {"name": "Short test line", "file": str(SHORT), "sha256": _sha256(SHORT)}
    assert made["vehicle_file"] == {"file": str(bus), "sha256": _sha256(bus)}
    assert (made["ds_m"], made["eps_mps"], made["max_iterations"]) == (20.0, 1e-3, 20)
    expected = socp.vehicle(mass_kg=12000, egu_power_max_kw=150, decel_max_mps2=float("inf"),
                            battery_scale=2).file_keys()
    assert s["vehicle"] == {**expected, "decel_max_mps2": "inf"}  # every parameter in file units; JSON has no inf
    bus.write_text("mass_kg = 18000\n")  # the vehicle file changes: the summary still knows
    r = run_socp("run", SHORT, "--ds", "20", "--no-plot", "--out", "b", "--vehicle", "a/summary.json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    again = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert again["vehicle"] == s["vehicle"]
    assert rel(again["fuel_mj"], s["fuel_mj"]) < 1e-9


def test_filter_summary_records_cycles_and_options(tmp_path):
    r = run_socp("filter", "manhattan", "--speed-margin-kmh", "4", "--no-plot", "--out", "f", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "f" / "summary.json").read_text())
    made = s["produced_by"]
    (cycle,) = made["cycles"]
    assert cycle["name"] == "manhattan" and cycle["sha256"] == _sha256(socp.model.bundled_cycles()["manhattan"])
    assert made["cycle_options"]["speed_margin_kmh"] == 4.0 and made["stretch"] is False
    assert made["stops"] is None and made["vehicle_file"] is None
    assert s["vehicle"]["mass_kg"] == 15000.0


def test_vehicle_from_a_file_without_one_names_the_file(tmp_path):
    f = tmp_path / "other.json"
    f.write_text('{"fuel_mj": 1.0}\n')
    r = run_socp("run", SHORT, "--vehicle", f, "--out", "o", cwd=tmp_path)
    assert r.returncode == 1 and r.stderr.startswith(f"socp: error: {f}: no \"vehicle\" object")
    f.write_text('{"vehicle": {"mass_kg": -5}}\n')
    r = run_socp("run", SHORT, "--vehicle", f, "--out", "o", cwd=tmp_path)
    assert r.returncode == 1 and f"{f}: vehicle: mass_kg must be > 0" in r.stderr
