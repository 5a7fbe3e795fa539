"""Traffic signals at the command line: the issue's own command on route 91, a route file
with [[signals]], and a bad signals file."""

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import SHARED_CYCLES

from socp_process import socp

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
R91 = [SHARED_CYCLES / f"bus_tum_route91_measured{suffix}.csv" for suffix in ("", "_stops", "_signals")]


@pytest.mark.skipif(not R91[2].exists(), reason="the TUM route 91 data is not beside the checkout")
def test_filter_route91_with_its_stops_and_signals(tmp_path):
    r = socp("filter", R91[0], "--stops", R91[1], "--signals", R91[2], "--json", "--out", "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["status"] == "optimal" and summary["verified"]
    rows = summary["signals"]["signals"]
    assert len(rows) == 13 and all(row["outside_green_s"] == 0.0 for row in rows)
    assert summary["produced_by"]["signals"]["sha256"]
    csv = np.genfromtxt(tmp_path / "out" / "signals.csv", delimiter=",", names=True)
    assert np.allclose(csv["passing_time_s"], [row["passing_time_s"] for row in rows])
    assert {p.name for p in (tmp_path / "out").iterdir()} >= {"signals.csv", "signals.png", "cycle.csv", "summary.json"}


def test_run_a_route_file_with_signals(tmp_path):
    r = socp("run", EXAMPLES / "signal_line.toml", "--no-plot", "--out", "out", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "Signals: 2; passed on green (checked against the signal timings): 2" in r.stdout
    assert "price of the signals: fuel" in r.stdout
    cycle = np.loadtxt(tmp_path / "out" / "cycle.csv", delimiter=",", skiprows=1)
    # the bus keeps its timetable: it leaves the middle stop at 5 + 95 + 20 s
    standing = cycle[(cycle[:, 1] == 0) & (np.abs(cycle[:, 2] - 900) < 1.5), 0]
    assert standing.max() >= 119.0


def test_a_bad_signals_file_is_one_line_naming_the_line(tmp_path):
    bad = tmp_path / "signals.csv"
    bad.write_text("signal_position_m,t_first_green_s,green_s,red_s\n110,96.7,52,98\n207,71.7,-30,121\n")
    r = socp("filter", "manhattan", "--signals", bad, "--out", "out", cwd=tmp_path)
    assert r.returncode == 1
    assert r.stderr == f"socp: error: {bad}: line 3: green_s must be > 0 s, got -30\n"


def test_a_green_out_of_reach_on_the_coarse_grid_only_is_refused_with_the_grid_named(tmp_path):
    """The refusal says the grid is the cause, and the command line adds the option."""
    import socp as lib
    from signal_lines import signal_line_toml  # bench/, on the tests' path (conftest)
    from socp.apps.signals.reach import reach

    def mapping(green_s):
        return {"name": "tight green", "stops": [{"position_m": 0.0}, {"position_m": 900.0, "max_time_s": 200.0}],
                "speed_limit": {"position_m": [0.0], "kmh": [50.0]},
                "signals": [{"position_m": 450.0, "t_first_green_s": 0.0, "green_s": green_s, "red_s": 1000.0}]}

    earliest = [reach(lib.model.route_from_mapping(mapping(100.0)), lib.Vehicle(), ds).before_s[0, 1, 0]
                for ds in (30.0, 7.5)]
    path = tmp_path / "tight.toml"
    path.write_text(signal_line_toml(mapping(0.5 * sum(earliest) + 1.0)))  # aimed end between the two
    r = socp("run", path, "--ds", "30", "--out", "out", cwd=tmp_path)
    assert r.returncode == 1
    assert r.stderr.startswith("socp: error: signal 1 at 450 m: no green window can be reached")
    assert "on a grid of ds 7.5 m one can" in r.stderr and "try a smaller --ds than 30 m" in r.stderr
    assert "\n" not in r.stderr.rstrip("\n")
