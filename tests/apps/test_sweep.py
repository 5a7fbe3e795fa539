"""Sweeps: grid x routes, failed cases as rows, CLI files, resume after a kill, worker
deaths, Dask, progress bar."""

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA, TOL, rel

from socp.model import InputError, cycle_from_arrays, load_route, vehicle_from_mapping
from socp.apps.solve import solve
from socp.cli import main
from socp.errors import SocpError
from socp.apps.filtering import filter_cycles
from socp.apps.sweep import Task, case_key, run_case, sweep

SHORT = DATA / "short_line.toml"
# (egu 60 kW, battery 5 kW) cannot meet the 80 s budget of the first interval: ScheduleError
GRID = {"egu_power_max_kw": [180.0, 60.0], "battery_power_max_kw": [79.2, 5.0]}


def _csv_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _by_params(table):
    return {(r["egu_power_max_kw"], r["battery_power_max_kw"]): r for r in table}


# ---------------------------------------------------------------------------- API

@pytest.fixture(scope="module")
def short_sweep():
    return sweep(GRID, [str(SHORT)], ds=20.0, workers=0)


def test_the_table_is_one_type_a_list_of_records_and_a_frame_on_request(short_sweep):
    from socp.apps.sweep import SweepTable

    assert isinstance(short_sweep, SweepTable) and all(isinstance(r, dict) for r in short_sweep)
    frame = sweep(GRID, [str(SHORT)], ds=20.0, workers=0, frame=True)
    assert sorted(r["case_id"] for r in short_sweep) == sorted(frame["case_id"])
    assert [r["status"] for r in sorted(short_sweep, key=lambda r: r["case_id"])] == \
        frame.sort_values("case_id")["status"].tolist()
    assert list(short_sweep.to_frame().columns) == list(frame.columns) == short_sweep.columns


def test_api_grid_rows_and_infeasible_case(short_sweep):
    table = short_sweep
    assert len(table) == 4
    assert list(table.columns[:4]) == ["case_id", "route", "egu_power_max_kw", "battery_power_max_kw"]
    rows = _by_params(table)
    assert set(rows) == {(180.0, 79.2), (180.0, 5.0), (60.0, 79.2), (60.0, 5.0)}
    bad = rows[(60.0, 5.0)]
    assert bad["status"] == "infeasible" and not bad["converged"] and not bad["verified"]
    assert bad["error"].startswith("ScheduleError:") and "interval 1 (0 m -> 640 m)" in bad["error"]
    assert bad["fuel_mj"] is None  # a row is the list of dicts: no figure of a case that failed
    for key, r in rows.items():
        if key == (60.0, 5.0):
            continue
        assert r["status"] == "optimal" and r["converged"] and r["verified"], r
        assert r["error"] == ""
        # an independent solve of the same vehicle gives the same figures
        veh = vehicle_from_mapping({"egu_power_max_kw": key[0], "battery_power_max_kw": key[1]})
        s = solve(load_route(SHORT), veh, ds=20.0).summary()
        assert rel(r["fuel_mj"], s["fuel_mj"]) < TOL["update_vs_fresh"]
        assert rel(r["fuel_l_per_100km"], s["fuel_l_per_100km"]) < TOL["update_vs_fresh"]
        assert r["driving_time_s"] == pytest.approx(s["driving_time_s"], rel=TOL["update_vs_fresh"])
        assert r["iterations"] >= 2 and r["solve_time_s"] > 0
    # a weaker vehicle burns more fuel on the same line
    assert rows[(60.0, 79.2)]["fuel_mj"] > rows[(180.0, 79.2)]["fuel_mj"]
    assert [r["case_id"] for r in table] == [case_key(str(SHORT), c) for c in
                                         ({"egu_power_max_kw": e, "battery_power_max_kw": b}
                                          for e in GRID["egu_power_max_kw"] for b in GRID["battery_power_max_kw"])]


def test_structure_reuse_matches_fresh_assembly(short_sweep):
    fresh = sweep(GRID, [str(SHORT)], ds=20.0, workers=0, reuse=False, frame=True)
    reused = short_sweep.to_frame()
    ok = reused["status"] == "optimal"
    # every case solves but the one that cannot meet its budget, so the figures below compare three
    assert list(zip(reused["egu_power_max_kw"][~ok], reused["battery_power_max_kw"][~ok])) == [(60.0, 5.0)]
    # in one process the first case assembles, the next ones move the solver to their vehicle
    assert reused["reused"].tolist()[:3] == [False, True, True]
    assert not fresh["reused"][ok].any()
    assert np.allclose(reused["fuel_mj"][ok], fresh["fuel_mj"][ok], rtol=TOL["update_vs_fresh"], atol=0)
    assert fresh["status"].tolist() == reused["status"].tolist()


def test_explicit_cases_fill_base_values_and_list_falls_back_without_pandas():
    cases = [{"egu_power_max_kw": 150}, {"mass_kg": 16000}]
    rows = sweep(cases, str(SHORT), ds=20.0, workers=0, frame=False)
    assert isinstance(rows, list) and len(rows) == 2
    assert rows[0]["mass_kg"] == 15000.0 and rows[0]["egu_power_max_kw"] == 150.0
    assert rows[1]["egu_power_max_kw"] == 180.0 and rows[1]["mass_kg"] == 16000.0
    assert all(r["status"] == "optimal" for r in rows)
    assert rows[1]["fuel_mj"] > rows[0]["fuel_mj"] * 0.9  # both real numbers
    assert rows[1]["fuel_mj"] != rows[0]["fuel_mj"]


def test_cycle_route_uses_cycle_mean_speed_like_filter_cycles(tmp_path):
    # two trapezoids with a stop between them
    v = np.concatenate([np.zeros(3), np.linspace(0, 30, 11), np.full(20, 30.0), np.linspace(30, 0, 11), np.zeros(6),
                        np.linspace(0, 40, 13), np.full(15, 40.0), np.linspace(40, 0, 13), np.zeros(3)])
    path = tmp_path / "two_hills.csv"
    path.write_text("time_s,speed_kmh\n" + "".join(f"{i},{x:.4f}\n" for i, x in enumerate(v)))
    veh = {"egu_power_max_kw": 150.0}
    row = sweep(veh, [str(path)], ds=10.0, workers=0, frame=False)[0]
    fr = filter_cycles([cycle_from_arrays(np.arange(v.size), np.round(v, 4), name="two_hills")],
                       vehicle_from_mapping(veh), ds=10.0)
    assert row["status"] == "optimal"
    assert rel(row["fuel_mj"], fr.result.summary()["fuel_mj"]) < TOL["update_vs_fresh"]
    assert row["iterations"] == fr.result.iterations


def test_route_names_and_paths_resolve():
    from socp.apps.sweep import route_spec

    line = route_spec("example_line")
    assert line.kind == "route" and Path(line.source).name == "example_line.toml"
    assert route_spec("braunschweig").kind == "cycle"
    rel_path = route_spec("short_line.toml", base_dir=DATA)
    assert rel_path.kind == "route" and rel_path.label == "short_line.toml" and Path(rel_path.source) == SHORT
    assert route_spec(load_route(SHORT)).kind == "object"


@pytest.mark.parametrize("params, routes, message", [
    ({"battery_energy_max_kw": [1.0]}, [str(SHORT)], "did you mean 'battery_energy_max_kwh'"),
    ({"egu_power_max_kw": ["a lot"]}, [str(SHORT)], "finite numbers"),
    ({"egu_power_max_kw": []}, [str(SHORT)], "no values"),
    ({"egu_power_max_kw": [150]}, ["braunschwieg"], "did you mean 'braunschweig'"),
    ({"egu_power_max_kw": [150]}, ["missing.toml"], "not found"),
    ({"egu_power_max_kw": [150, 150.0]}, [str(SHORT)], "listed twice"),
])
def test_bad_input_fails_before_any_case(params, routes, message):
    with pytest.raises(InputError, match=message):
        sweep(params, routes, ds=20.0, workers=0)


def test_invalid_vehicle_in_grid_is_a_row():
    rows = sweep({"battery_energy_max_kwh": [0.1, 1.2]}, [str(SHORT)], ds=20.0, workers=0, frame=False)
    assert rows[0]["status"] == "invalid" and "battery energy window" in rows[0]["error"]
    assert rows[1]["status"] == "optimal"


def test_out_dir_refuses_other_settings_and_drops_cut_off_row(tmp_path):
    out = tmp_path / "out"
    first = sweep({"egu_power_max_kw": [180.0, 150.0]}, [str(SHORT)], ds=20.0, workers=0, out=out)
    with pytest.raises(InputError, match="other settings.*ds_m"):
        sweep({"egu_power_max_kw": [180.0]}, [str(SHORT)], ds=25.0, workers=0, out=out)
    # a kill in the middle of a write leaves a cut-off last line: that case runs again, once
    lines = (out / "results.csv").read_text().splitlines(keepends=True)
    assert len(lines) == 3
    (out / "results.csv").write_text(lines[0] + lines[1] + lines[2][: len(lines[2]) // 2])
    seen = []
    again = sweep({"egu_power_max_kw": [180.0, 150.0]}, [str(SHORT)], ds=20.0, workers=0, out=out, on_row=seen.append)
    assert [r["egu_power_max_kw"] for r in seen] == [150.0]
    rows = _csv_rows(out / "results.csv")
    assert sorted(r["case_id"] for r in rows) == sorted(r["case_id"] for r in first)
    assert np.allclose([r["fuel_mj"] for r in again], [r["fuel_mj"] for r in first], rtol=1e-9)


def test_missing_dask_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(SocpError, match=r'pip install "\.\[distributed\]"'):
        sweep({"egu_power_max_kw": [180.0]}, [str(SHORT)], ds=20.0, scheduler="local-cluster")


# ---------------------------------------------------------------------------- workers that die or raise

def _marker(task: Task) -> Path:
    return Path(task.route.source).parent / f"attempted-{task.case_id}"


def dying_runner(task: Task):
    """Kills its worker for egu 61 kW always, for egu 62 kW on the first attempt only."""
    egu = dict(task.params)["egu_power_max_kw"]
    if egu == 61.0:
        os._exit(3)
    if egu == 62.0 and not _marker(task).exists():
        _marker(task).touch()
        os._exit(3)
    return run_case(task)


def raising_runner(task: Task):
    egu = dict(task.params)["egu_power_max_kw"]
    if egu == 61.0:
        raise RuntimeError("this task always fails")
    if egu == 62.0 and not _marker(task).exists():
        _marker(task).touch()
        raise RuntimeError("this task fails once")
    return run_case(task)


def _check_retried(table, n):
    rows = list(table)
    assert len(rows) == n and len({r["case_id"] for r in rows}) == n
    by = {r["egu_power_max_kw"]: r for r in rows}
    assert by[61.0]["status"] == "worker failed" and "twice" in by[61.0]["error"]
    for egu, r in by.items():
        if egu != 61.0:
            assert r["status"] == "optimal", (egu, r["error"])


def test_dead_worker_is_retried_once_then_a_row(tmp_path):
    route = tmp_path / "line.toml"
    shutil.copy(SHORT, route)
    egus = [180.0, 61.0, 170.0, 62.0, 160.0, 150.0]
    table = sweep({"egu_power_max_kw": egus}, [str(route)], ds=20.0, workers=2, _runner=dying_runner,
                  out=tmp_path / "out")
    _check_retried(table, len(egus))
    assert "died" in table.to_frame().set_index("egu_power_max_kw").loc[61.0, "error"]
    assert len(_csv_rows(tmp_path / "out" / "results.csv")) == len(egus)


def test_task_that_raises_is_retried_once_in_process(tmp_path):
    route = tmp_path / "line.toml"
    shutil.copy(SHORT, route)
    table = sweep({"egu_power_max_kw": [61.0, 62.0, 180.0]}, [str(route)], ds=20.0, workers=0, _runner=raising_runner)
    _check_retried(table, 3)
    assert "always fails" in table.to_frame().set_index("egu_power_max_kw").loc[61.0, "error"]


def test_one_writer_per_output_folder(tmp_path):
    from socp.apps.sweep import ResultStore

    store = ResultStore(tmp_path, ["mass_kg"], {"format": 1})
    try:
        with pytest.raises(SocpError, match="another sweep is writing"):
            ResultStore(tmp_path, ["mass_kg"], {"format": 1})
    finally:
        store.close()
    ResultStore(tmp_path, ["mass_kg"], {"format": 1}).close()  # free again once closed


def test_import_is_light(tmp_path):
    code = "import sys, socp.apps.sweep; print(sorted(m for m in ('dask', 'distributed', 'pandas') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


SOLVER_MODULES = ("numba", "clarabel", "scipy", "qdldl", "socp.core", "socp.assemble")


def test_the_sweeps_own_process_loads_no_solver_on_workers(tmp_path):
    """``socp sweep`` on worker processes: the cases are solved there, so the command's own
    process never imports numba, Clarabel, scipy or the solver (its start-up is that much
    shorter), nor pandas (results.parquet is written without it), and its rows are the same
    as those solved in one process."""
    toml = _write_sweep(tmp_path / "study", "egu_power_max_kw = [180, 170]")
    code = ("import sys\nfrom socp.cli import main\nif __name__ == '__main__':\n"
            f"    code = main(['sweep', {str(toml)!r}, '--out', {str(tmp_path / 'out')!r}, '--workers', '2', '--quiet'])\n"
            f"    print(code, sorted(m for m in sys.modules if m.startswith({SOLVER_MODULES + ('pandas',)!r})))\n")
    script = tmp_path / "run_sweep.py"
    script.write_text(code)
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["0", "[]"], out.stdout
    inline = sweep({"egu_power_max_kw": [180.0, 170.0]}, ["lines/short.toml"], ds=20.0, workers=0,
                   base_dir=tmp_path / "study")
    rows = {float(r["egu_power_max_kw"]): r for r in _csv_rows(tmp_path / "out" / "results.csv")}
    for r in inline:
        assert rows[r["egu_power_max_kw"]]["status"] == r["status"] == "optimal"
        assert rel(float(rows[r["egu_power_max_kw"]]["fuel_mj"]), r["fuel_mj"]) < TOL["scp_from_another_start"]


# ---------------------------------------------------------------------------- Dask

def test_dask_local_cluster_matches_local_run(short_sweep, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        table = sweep(GRID, [str(SHORT)], ds=20.0, scheduler=cluster.scheduler_address, frame=True)
        route = tmp_path / "line.toml"
        shutil.copy(SHORT, route)
        with distributed.Client(cluster) as client:
            retried = sweep({"egu_power_max_kw": [180.0, 61.0, 62.0]}, [str(route)], ds=20.0, scheduler=client,
                            _runner=raising_runner)
    short = short_sweep.to_frame()
    assert table["status"].tolist() == short["status"].tolist()
    ok = table["status"] == "optimal"
    assert ok.sum() == 3
    assert np.allclose(table["fuel_mj"][ok], short["fuel_mj"][ok], rtol=TOL["update_vs_fresh"])
    _check_retried(retried, 3)


# ---------------------------------------------------------------------------- CLI

def _write_sweep(folder: Path, grid: str, extra: str = "") -> Path:
    (folder / "lines").mkdir(parents=True, exist_ok=True)
    shutil.copy(SHORT, folder / "lines" / "short.toml")
    path = folder / "sweep.toml"
    path.write_text(f'routes = ["lines/short.toml"]\nds = 20.0\n{extra}\n[grid]\n{grid}\n')
    return path


def test_cli_end_to_end(tmp_path, capsys):
    toml = _write_sweep(tmp_path / "study", "egu_power_max_kw = [180, 60]\nbattery_power_max_kw = [79.2, 5]")
    out = tmp_path / "out"
    code = main(["sweep", str(toml), "--out", str(out), "--workers", "2"])
    captured = capsys.readouterr()
    assert code == 2  # one case is infeasible: its row says so, the exit status too
    assert "4 cases: 3 optimal, 1 infeasible" in captured.out
    rows = _csv_rows(out / "results.csv")
    assert len(rows) == 4 and {r["route"] for r in rows} == {"lines/short.toml"}
    assert sorted(r["status"] for r in rows) == ["infeasible", "optimal", "optimal", "optimal"]
    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    pq = pd.read_parquet(out / "results.parquet")
    assert sorted(pq["case_id"]) == sorted(r["case_id"] for r in rows)
    assert np.allclose(pq.sort_values("case_id")["fuel_mj"].to_numpy(dtype=float),
                       [float(r["fuel_mj"] or "nan") for r in sorted(rows, key=lambda r: r["case_id"])],
                       equal_nan=True)
    for name in ("fuel.png", "fuel_heatmap.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    # the same command again: everything is there, nothing runs, nothing is added
    before = (out / "results.csv").read_bytes()
    assert main(["sweep", str(toml), "--out", str(out), "--quiet"]) == 2
    assert (out / "results.csv").read_bytes() == before


def test_cli_bad_file_suggests_key(tmp_path, capsys):
    toml = _write_sweep(tmp_path, "egu_power_max_kw = [180]", extra="dss = 10.0")
    assert main(["sweep", str(toml), "--out", str(tmp_path / "o")]) == 1
    assert "unknown key 'dss'; did you mean 'ds'?" in capsys.readouterr().err
    toml = _write_sweep(tmp_path, "egu_power_max = [180]")
    assert main(["sweep", str(toml), "--out", str(tmp_path / "o")]) == 1
    assert "did you mean 'egu_power_max_kw'" in capsys.readouterr().err


def test_progress_bar_shown_and_silent_with_quiet(tmp_path, capsys, monkeypatch):
    toml = _write_sweep(tmp_path, "egu_power_max_kw = [180, 170]")
    assert main(["sweep", str(toml), "--out", str(tmp_path / "p"), "--workers", "0"]) == 0
    assert capsys.readouterr().err == ""  # stderr is not a terminal: no bar (as run and filter; issue 21)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)  # as on a terminal
    assert main(["sweep", str(toml), "--out", str(tmp_path / "a"), "--workers", "0"]) == 0
    err = capsys.readouterr().err
    assert "sweep: 100%" in err and "2/2" in err and ("case/s" in err or "s/case" in err)
    assert main(["sweep", str(toml), "--out", str(tmp_path / "b"), "--workers", "0", "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""
    assert len(_csv_rows(tmp_path / "b" / "results.csv")) == 2


def _live_in_group(pgid: int) -> list[int]:
    """Processes of this process group that are still running (not zombies); Linux /proc."""
    live = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                live.append(int(d.name))
    return live


def _start_sweep(cmd, cwd, csv_path: Path, rows: int):
    """The sweep ``cmd`` in a process group of its own, once ``rows`` rows are in its file."""
    proc = subprocess.Popen(cmd, cwd=cwd, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if csv_path.exists() and csv_path.read_text().count("\n") >= 1 + rows:
            break
        time.sleep(0.02)
    return proc


def _wait_group_gone(pgid: int, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while _live_in_group(pgid) and time.monotonic() < deadline:
        time.sleep(0.1)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_resume_after_kill(tmp_path):
    masses = [14000, 14500, 15000, 15500, 16000, 16500]
    egus = [150, 160, 170, 180, 190, 200]
    toml = _write_sweep(tmp_path / "study", f"mass_kg = {masses}\negu_power_max_kw = {egus}")
    toml.write_text(toml.read_text().replace("ds = 20.0", "ds = 10.0"))
    out = tmp_path / "out"
    csv_path = out / "results.csv"
    total = len(masses) * len(egus)
    cmd = [sys.executable, "-m", "socp", "sweep", str(toml), "--out", str(out), "--workers", "1", "--quiet"]
    proc = _start_sweep(cmd, tmp_path, csv_path, rows=3)
    try:
        assert proc.poll() is None, f"the sweep ended before it could be killed: {proc.communicate()}"
        proc.kill()  # SIGKILL to the sweep's process only: its pool workers must not linger
        proc.wait(timeout=30)
        _wait_group_gone(proc.pid, 15)
        assert not _live_in_group(proc.pid), "worker processes outlived the killed sweep"
    finally:
        if proc.poll() is None:
            proc.kill()
        if _live_in_group(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    first = csv_path.read_text()
    done_first = [r["case_id"] for r in _csv_rows(csv_path)]
    assert 3 <= len(done_first) < total

    again = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    final = csv_path.read_text()
    rows = _csv_rows(csv_path)
    expected = {case_key("lines/short.toml", {"mass_kg": m, "egu_power_max_kw": e}) for m in masses for e in egus}
    assert len(rows) == total
    assert sorted(r["case_id"] for r in rows) == sorted(expected)  # every case exactly once
    complete = first[: first.rfind("\n") + 1]
    assert final.startswith(complete)  # the rows of the killed run were kept, not redone
    assert all(r["status"] == "optimal" for r in rows)


def test_cli_local_cluster_from_file(tmp_path):
    pytest.importorskip("dask.distributed")
    toml = _write_sweep(tmp_path, "egu_power_max_kw = [180, 170, 160]", extra='scheduler = "local-cluster"\nworkers = 2')
    assert main(["sweep", str(toml), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    rows = _csv_rows(tmp_path / "o" / "results.csv")
    assert len(rows) == 3 and all(r["status"] == "optimal" for r in rows)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
def test_ctrl_c_is_one_line_keeps_rows_and_resumes(tmp_path):
    """Ctrl+C as a terminal sends it (SIGINT to the process group): one line, exit 130, the
    workers gone within seconds, the finished rows kept, and the same command resumes."""
    masses = [14000, 14500, 15000, 15500, 16000, 16500]
    toml = _write_sweep(tmp_path / "study", f"mass_kg = {masses}\negu_power_max_kw = [150, 170, 190]")
    toml.write_text(toml.read_text().replace("ds = 20.0", "ds = 10.0"))
    out = tmp_path / "out"
    csv_path = out / "results.csv"
    cmd = [sys.executable, "-m", "socp", "sweep", str(toml), "--out", str(out), "--workers", "2"]
    proc = _start_sweep(cmd, tmp_path, csv_path, rows=2)
    try:
        assert proc.poll() is None, f"the sweep ended before it could be interrupted: {proc.communicate()}"
        os.killpg(proc.pid, signal.SIGINT)  # as a terminal sends Ctrl+C: to the whole group
        _, err = proc.communicate(timeout=30)
        _wait_group_gone(proc.pid, 10)
        assert not _live_in_group(proc.pid), "worker processes outlived the interrupted sweep"
    finally:
        if _live_in_group(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130
    assert "Traceback" not in err and "Error" not in err
    assert err.rstrip().splitlines()[-1].startswith("socp: interrupted; finished cases are in")
    done = _csv_rows(csv_path)
    assert 2 <= len(done) < len(masses) * 3
    again = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    rows = _csv_rows(csv_path)
    assert len(rows) == len({r["case_id"] for r in rows}) == len(masses) * 3
    assert rows[: len(done)] == done  # kept, not redone


def test_sweep_json_records_what_produced_the_rows(tmp_path):
    import hashlib
    import json

    import socp

    toml = _write_sweep(tmp_path / "study", "egu_power_max_kw = [180, 170]")
    out = tmp_path / "out"
    assert main(["sweep", str(toml), "--out", str(out), "--workers", "0", "--quiet"]) == 0
    manifest = json.loads((out / "sweep.json").read_text())
    (run,) = manifest["runs"]
    route = tmp_path / "study" / "lines" / "short.toml"
    assert run["socp"] == socp.__version__ and run["clarabel"]
    assert run["command"] == f"socp sweep {toml} --out {out} --workers 0 --quiet"
    assert run["sweep_file"]["sha256"] == hashlib.sha256(toml.read_bytes()).hexdigest()
    assert run["routes"] == [{"label": "lines/short.toml", "file": str(route),
                              "sha256": hashlib.sha256(route.read_bytes()).hexdigest()}]
    assert run["vehicle"] == socp.Vehicle().file_keys()
    # a second invocation adds its record; a changed route file is refused, not mixed in
    assert main(["sweep", str(toml), "--out", str(out), "--workers", "0", "--quiet"]) == 0
    assert len(json.loads((out / "sweep.json").read_text())["runs"]) == 2
    route.write_text(route.read_text().replace("max_time_s = 95.0", "max_time_s = 96.0"))
    with pytest.raises(InputError, match="route 'lines/short.toml' changed since its results there were computed"):
        sweep({"egu_power_max_kw": [180.0, 170.0]}, ["lines/short.toml"], ds=20.0, workers=0, out=out,
              base_dir=tmp_path / "study")


def test_out_that_is_a_file_is_refused_before_any_case(tmp_path):
    taken = tmp_path / "taken"
    taken.write_text("")
    with pytest.raises(InputError, match="is an existing file"):
        sweep({"egu_power_max_kw": [180.0]}, [str(SHORT)], ds=20.0, workers=0, out=taken)
