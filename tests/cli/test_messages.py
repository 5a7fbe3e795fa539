"""Messages a person reads: what gets past an infeasible cycle, when the grid may be the
cause, and one way of counting stops."""

import json

from conftest import DATA

from socp_process import socp

SHORT = DATA / "short_line.toml"


def test_infeasible_cycle_suggests_stretch(tmp_path):
    r = socp("filter", "us06", "--out", "o", cwd=tmp_path)
    assert r.returncode == 1 and len(r.stderr.splitlines()) == 1
    assert "the minimum achievable time is" in r.stderr
    assert r.stderr.rstrip().endswith("; --stretch relaxes such budgets to the vehicle's minimum time plus 1 %")
    assert "grid may be" not in r.stderr  # 10 m is fine enough


def test_a_coarse_grid_is_refined_where_the_road_allows_the_budget(tmp_path):
    # at ds 300 m both intervals' grid minimum times miss their budgets, the road's do not
    # (issue 25, item 4): socp run refines those intervals and says so
    r = socp("run", SHORT, "--ds", "300", "--no-plot", "--out", "o", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert ("Note: interval 1 (0 m -> 640 m) solved at ds 37.5 m: its budget 80.00 s is below the ds 300 m grid's "
            "minimum time") in r.stdout
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["verified"]
    # a budget the road itself refuses is a fact of the road: no grid is named as the cause
    tight = tmp_path / "tight.toml"
    tight.write_text(SHORT.read_text().replace("max_time_s = 95.0", "max_time_s = 20.0"))
    for ds in ("10", "300"):
        r = socp("run", tight, "--ds", ds, "--out", "o", cwd=tmp_path)
        assert r.returncode == 1 and "interval 2 (640 m -> 1400 m)" in r.stderr and "grid may be" not in r.stderr
        assert "on the road" in r.stderr


def test_cycles_and_filter_count_stops_alike(tmp_path):
    listed = socp("cycles", cwd=tmp_path).stdout
    row = next(line.split() for line in listed.splitlines() if line.startswith("braunschweig "))
    r = socp("filter", "braunschweig", "--no-plot", "--out", "o", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    stops = len(json.loads((tmp_path / "o" / "summary.json").read_text())["stop_arrival_times_s"])
    assert int(row[3]) == stops == 30
    assert f"Stops: {stops};" in r.stdout



def test_the_command_line_names_the_flag_of_a_parameter(tmp_path):
    # two runs of one line (1110 m, 1120 m), the second with a standstill half-way: the model
    # asks for the stop positions by parameter, the command line names --stops
    ramp = [3.6 * i for i in range(11)]
    leg = lambda cruise: ramp + [36.0] * cruise + ramp[::-1]  # noqa: E731
    runs = {"one.csv": [0.0] * 5 + leg(100) + [0.0] * 5,
            "two.csv": [0.0] * 5 + leg(45) + [0.0] * 20 + leg(45) + [0.0] * 5}
    for name, speeds in runs.items():
        (tmp_path / name).write_text("time_s,speed_kmh\n" + "".join(f"{t},{v!r}\n" for t, v in enumerate(speeds)))
    r = socp("filter", *runs, "--out", "o", cwd=tmp_path)
    assert r.returncode == 1 and len(r.stderr.splitlines()) == 1
    assert r.stderr.rstrip().endswith("run 'two' has 3 stops, run 'one' has 2; give the stop positions to align "
                                      "them (--stops)")
