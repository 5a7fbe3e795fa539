"""Powertrains compared in one sweep, and a depot's days as one sweep (issue 27, items 2-3):
one row per vehicle file with its own energy columns, energy per km and cost (re-derived here
from the row's own figures), and day files swept on a Dask LocalCluster, killed and resumed."""

import csv
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import DATA, day_toml, rel

from socp.apps.day import solve_day
from socp.apps.sweep import sweep
from socp.model import InputError
from socp.model.day import load_day

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
VEHICLES = ["series_hybrid_bus", "battery_electric_bus", "fuel_cell_bus", "plug_in_bus"]
PRICES = {"fuel_eur_per_l": 1.6, "hydrogen_eur_per_kg": 9.0, "electricity_eur_per_kwh": 0.25}


def test_four_vehicle_files_on_the_built_in_line_give_one_comparable_row_each():
    from socp.model import load_vehicle

    files = [f"vehicles/{v}.toml" for v in VEHICLES]
    rows = sweep({"vehicle": files}, ["example_line"], ds=20.0, workers=0, base_dir=EXAMPLES, cost=PRICES)
    assert [r["vehicle"] for r in rows] == files
    for r in rows:
        assert r["status"] == "optimal" and r["verified"], (r["vehicle"], r["error"])
        veh = load_vehicle(EXAMPLES / r["vehicle"])
        assert r["powertrain"] == veh.powertrain and r["distance_m"] == pytest.approx(22090.0)
        km = r["distance_m"] / 1e3
        per_100km = 100.0 / km
        if veh.powertrain == "battery-electric":  # the battery's energy alone, bought through the charger
            assert r["fuel_mj"] is None and r["hydrogen_kg"] is None
            assert rel(r["energy_kwh_per_km"], r["battery_energy_used_kwh"] / km) < 1e-9
            cost = r["battery_energy_used_kwh"] / veh.charger_efficiency * PRICES["electricity_eur_per_kwh"]
        elif veh.powertrain == "fuel-cell":
            assert r["hydrogen_kg"] > 0 and r["fuel_l_per_100km"] is None
            cost = r["hydrogen_kg"] * PRICES["hydrogen_eur_per_kg"]
        elif veh.powertrain == "plug-in-series":
            assert r["fuel_mj"] > 0 and r["electricity_kwh"] > 0
            cost = (r["fuel_l_per_100km"] / per_100km * PRICES["fuel_eur_per_l"]
                    + r["electricity_kwh"] * PRICES["electricity_eur_per_kwh"])
        else:
            assert r["fuel_mj"] > 0 and r["electricity_kwh"] is None
            cost = r["fuel_l_per_100km"] / per_100km * PRICES["fuel_eur_per_l"]
        assert rel(r["energy_cost_eur_per_100km"], cost * per_100km) < 1e-6, r["vehicle"]
        assert r["energy_kwh_per_km"] > 0
    by = {r["powertrain"]: r for r in rows}
    # the battery bus turns the least energy into motion per km: no engine losses
    assert by["battery-electric"]["energy_kwh_per_km"] == min(r["energy_kwh_per_km"] for r in rows)


def test_charger_kw_is_a_days_key_only():
    from socp.model import InputError

    with pytest.raises(InputError, match="charger_kw is the power of a day's chargers"):
        sweep({"charger_kw": [50.0]}, [str(DATA / "short_line.toml")], workers=0)


def _day_files(folder: Path, repeats=(2, 3, 4)) -> list[str]:
    out = []
    for n in repeats:
        path = folder / f"block_{n}.toml"
        path.write_text(day_toml(n, 60.0, f"block {n}"))
        out.append(str(path))
    return out


def _csv_rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


SCRIPT = """
import sys
from socp.apps.sweep import sweep
if __name__ == "__main__":
    sweep(None, [], days=sys.argv[2:], ds=10.0, scheduler="local-cluster", workers=1, out=sys.argv[1])
"""


def test_a_depots_days_on_a_dask_local_cluster_resume_after_a_kill(tmp_path):
    pytest.importorskip("dask.distributed")
    days = _day_files(tmp_path)
    out = tmp_path / "depot"
    script = tmp_path / "depot_sweep.py"
    script.write_text(SCRIPT)
    # the first run is killed (its whole process group: the sweep and its cluster) once a row is on disk
    proc = subprocess.Popen([sys.executable, str(script), str(out), *days], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    results = out / "results.csv"
    deadline = time.monotonic() + 400
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if results.exists() and len(_csv_rows(results)) >= 1:
                break
            time.sleep(0.2)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    before = _csv_rows(results)
    assert 1 <= len(before) <= len(days), "the first run wrote no row before it was killed"
    seen = []
    rows = sweep(None, [], days=days, ds=10.0, scheduler="local-cluster", workers=1, out=out, on_row=seen.append)
    assert len(rows) == len(days) and len(seen) == len(days) - len(before)  # only the cases not on disk ran
    assert {r["case_id"] for r in before}.isdisjoint(r["case_id"] for r in seen)
    assert len(_csv_rows(results)) == len(days)
    for path, r in zip(days, rows):
        assert r["status"] == "optimal" and r["verified"], r["error"]
        alone = solve_day(load_day(path)).summary()  # the same day solved here, alone
        assert rel(r["grid_energy_kwh"], alone["grid_energy_kwh"]) < 1e-6
        assert rel(r["battery_energy_used_kwh"], alone["battery_energy_used_kwh"]) < 1e-6
        assert r["battery_energy_lowest_kwh"] >= 0.5 - 1e-6  # the window's floor holds all day
        assert r["distance_m"] == pytest.approx(alone["distance_km"] * 1e3)
    # a longer block draws more from the grid
    grid = [r["grid_energy_kwh"] for r in rows]
    assert grid == sorted(grid) and grid[0] < grid[-1]


def test_a_changed_trip_file_of_a_day_is_refused_on_resume(tmp_path):
    """sweep.json pins the files a day names, not only the day file: a trip's route file
    edited since the rows were computed is refused (naming it), an unchanged one resumes."""
    trip = tmp_path / "trip.toml"
    trip.write_text((DATA / "charger_line.toml").read_text())
    day = tmp_path / "day.toml"
    day.write_text(day_toml(1, 60.0, "one trip").replace(str(DATA / "charger_line.toml"), "trip.toml"))
    out = tmp_path / "out"
    rows = sweep(None, [], days=[str(day)], ds=10.0, workers=0, out=out)
    assert rows[0]["status"] == "optimal", rows[0]["error"]
    (record,) = json.loads((out / "sweep.json").read_text())["runs"][0]["routes"]
    assert record["files"] == [{"file": str(trip.resolve()),
                                "sha256": hashlib.sha256(trip.read_bytes()).hexdigest()}]
    seen = []
    sweep(None, [], days=[str(day)], ds=10.0, workers=0, out=out, on_row=seen.append)
    assert seen == []  # unchanged: the row on disk is the answer
    trip.write_text(trip.read_text() + "\n# edited\n")
    with pytest.raises(InputError, match=f"file {trip.resolve()} of day '{day}' changed since its results"):
        sweep(None, [], days=[str(day)], ds=10.0, workers=0, out=out)
    assert len(_csv_rows(out / "results.csv")) == 1  # nothing mixed in
