"""Filtering recorded cycles: real bus cycles, several runs, round trip, bad files, stretch."""

import json

import numpy as np
import pytest
from conftest import SHARED_CYCLES, TOL, rel

from socp.model import CycleOptions, InputError, cycle_from_arrays, cycles_to_route, read_cycle, read_stops, resolve_cycle
from socp.apps.backward import backward_simulate
from socp.cli import main
from socp.errors import ScheduleError
from socp.apps.filtering import filter_cycles

# Measured with the default bus: cbd (SAE J1376 trapezoids) is followable as it is; the
# other bus cycles accelerate beyond the EM torque of a 15 t bus somewhere.
BUS_CYCLES = {
    "manhattan": False, "braunschweig": False, "nybus": False, "cbd": True, "uddshdv": False,
    "bus_denver_16thst": False, "bus_nuremberg_r36": False,
}
MARGIN = CycleOptions().time_margin


def _check_filtered(fr, original_followable):
    res = fr.result
    assert res.ok, res.status
    assert res.optimum.verification.ok
    assert fr.filtered_report.followable, fr.filtered_report.describe()
    assert fr.filtered_report.count == 0
    for rep in fr.original_reports:
        assert rep.followable == original_followable, rep.describe()
    s = fr.summary()
    # every interval within its budget, and so every stop by the original time plus margins
    assert np.all(np.array(s["interval_times_s"]) <= np.array(s["budgets_s"]) + 1e-6)
    orig = np.array(s["original_stop_arrival_times_s"])
    filt = np.array(s["filtered_stop_arrival_times_s"])
    allowed = MARGIN * np.concatenate([[0.0], np.cumsum(np.array(s["budgets_s"]) / (1 + MARGIN))])
    # a given dwell (stops file) may differ from how long the trace stood there
    rs = fr.cycle_route.run_stops
    trace_dwell = np.mean([r.departure_s - r.arrival_s for r in rs], axis=0)
    allowed += np.concatenate([[0.0], np.cumsum(fr.result.grid.dwell_s - trace_dwell)[:-1]])
    assert np.all(filt <= orig + allowed + 1e-3)


@pytest.mark.parametrize("name", sorted(BUS_CYCLES))
def test_bus_cycles_filter_to_followable_verified_profiles(name):
    fr = filter_cycles([resolve_cycle(name)])
    _check_filtered(fr, BUS_CYCLES[name])
    assert fr.result.summary()["braking_energy_kwh"] >= 0


@pytest.mark.skipif(not (SHARED_CYCLES / "bus_tum_route91_measured.csv").exists(), reason="shared cycles not present")
def test_measured_tum_route_with_its_stops_file():
    cycle = read_cycle(SHARED_CYCLES / "bus_tum_route91_measured.csv")
    pos, dwell = read_stops(SHARED_CYCLES / "bus_tum_route91_measured_stops.csv")
    fr = filter_cycles([cycle], stop_positions_m=pos, stop_dwell_s=dwell)
    _check_filtered(fr, original_followable=False)
    # the 28 standstills of the trace are not all stops: only the 15 listed ones are
    assert fr.result.grid.stop_nodes.size == pos.size == 15
    assert np.allclose(fr.result.grid.dwell_s, dwell)


def _runs(seed=3, n=4):
    base = resolve_cycle("bus_nuremberg_r36")
    rng = np.random.default_rng(seed)
    runs = []
    for i in range(n):
        scale = rng.uniform(0.93, 1.07)  # a slower or faster run of the same line
        t = base.time_s * scale
        v = base.speed_mps / scale * (1 + 0.03 * np.sin(base.time_s / rng.uniform(15, 40) + rng.uniform(0, 6)))
        v[base.speed_mps == 0] = 0.0
        runs.append(cycle_from_arrays(t, v * 3.6, name=f"run{i}"))
    return runs


def _stops():
    from socp.model.cycle import detect_stops

    base = detect_stops(resolve_cycle("bus_nuremberg_r36"), CycleOptions())
    return base.position_m, base.departure_s - base.arrival_s


def test_runs_with_different_standstills_need_stop_positions():
    with pytest.raises(InputError, match=r"run 'run\d' has \d+ stops, run 'run0' has \d+; give the stop positions") as caught:
        cycles_to_route(_runs())
    # the model names the parameter, never a flag: the command line adds --stops (cli/messages.py)
    assert caught.value.option == "stop_positions_m" and "--" not in str(caught.value)


def test_several_runs_make_one_route():
    runs = _runs()
    opts = CycleOptions()
    stop_pos, stop_dwell = _stops()
    cr = cycles_to_route(runs, stop_pos, opts=opts)
    stops = [rs.position_m for rs in cr.run_stops]
    assert all(s.size == stops[0].size for s in stops)
    # reference = mean of the runs over distance; v_max = their windowed maximum + margin
    s = cr.reference_s_m
    per_run = []
    for c, rs in zip(runs, cr.run_stops):
        d = np.interp(c.distance_m, rs.position_m, cr.route.stop_positions_m)
        keep = (c.speed_mps >= opts.standstill_kmh / 3.6) & np.concatenate([[True], np.diff(d) > 0])
        per_run.append(np.interp(s, d[keep], c.speed_mps[keep]))
    per_run = np.array(per_run)
    inner = (s > 50) & (s < s[-1] - 50)
    near_stop = np.min(np.abs(s[:, None] - cr.route.stop_positions_m[None, :]), axis=1) < 30
    ok = inner & ~near_stop
    assert np.allclose(cr.reference_v_mps[ok], per_run.mean(axis=0)[ok], atol=0.05)
    vmax = cr.route.speed_limit_at(s)
    assert np.all(vmax + 1e-9 >= per_run.max(axis=0) + opts.speed_margin_kmh / 3.6)
    # budgets: mean duration of each interval over the runs
    dur = np.array([rs.arrival_s[1:] - rs.departure_s[:-1] for rs in cr.run_stops])
    assert np.allclose(cr.route.budget_s, dur.mean(axis=0) * (1 + opts.time_margin))
    fr = filter_cycles(runs, stop_positions_m=stop_pos, stop_dwell_s=stop_dwell)
    assert fr.result.ok and fr.filtered_report.followable
    q = cycles_to_route(runs, stop_pos, opts=CycleOptions(budget_quantile=0.0))
    assert np.allclose(q.route.budget_s, dur.min(axis=0) * (1 + opts.time_margin))


def test_run_of_another_length_is_named():
    runs = _runs(n=3)
    short = cycle_from_arrays(runs[2].time_s[:700], runs[2].speed_mps[:700] * 3.6, name="short_run")
    with pytest.raises(InputError, match="run 'short_run' is .* m long"):
        cycles_to_route([runs[0], runs[1], short])


def test_filtered_cycle_round_trip(tmp_path, capsys):
    code = main(["filter", "manhattan", "--out", str(tmp_path), "--json", "--no-plot"])
    assert code == 0
    s = json.loads(capsys.readouterr().out)
    for key in ("original_unfollowable_samples", "filtered_unfollowable_samples", "stop_arrival_times_s",
                "original_stop_arrival_times_s", "fuel_mj", "verified", "converged"):
        assert key in s
    back = read_cycle(tmp_path / "cycle.csv")
    assert np.allclose(np.diff(back.time_s), 1.0)
    assert abs(back.distance_m[-1] - s["distance_m"]) < 1e-3 * s["distance_m"]  # 0.1 %
    opts = CycleOptions()
    stops = cycles_to_route([back], opts=opts).run_stops[0]
    # the same stops, arrivals within one sample (1 s) of the filtered timetable
    assert stops.arrival_s.size == len(s["stop_arrival_times_s"])
    assert np.max(np.abs(stops.arrival_s - np.array(s["filtered_stop_arrival_times_s"]))) <= 1.0
    assert backward_simulate(back, __import__("socp").Vehicle()).followable


@pytest.mark.parametrize(
    "content, message",
    [
        ("", "empty file"),
        ("time_s,speed_kmh\n", "header only"),
        ("time_s,speed_kmh\n0,0\n1,nan\n", "line 3: speed_kmh is nan"),
        ("time_s,speed_kmh\n0,0\n1,-3\n", "line 3: negative speed"),
        ("time_s,speed_kmh\n0,0\n2,5\n1,3\n", "line 4: time goes back to 1 s"),
        ("time_s,speed_kmh\n0,0\n1,5\n1,3\n", "line 4: time repeats 1 s"),
        ("time_s,speed_kmh\n0,0\n1,fast\n", "line 3: speed_kmh 'fast' is not a number"),
        ("t,v\n0,0\n", "header must be 'time_s,speed_kmh'"),
        ("time_s,speed_kmh\n0,0\n1,0\n", "never moves"),
    ],
)
def test_bad_cycle_files(tmp_path, capsys, content, message):
    f = tmp_path / "bad.csv"
    f.write_text(content)
    with pytest.raises(InputError, match=message):
        read_cycle(f)
    code = main(["filter", str(f), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 1 and message.split(":")[-1].strip().split()[0] in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_light_duty_cycle_needs_stretch():
    cycle = resolve_cycle("us06")
    with pytest.raises(ScheduleError, match=r"interval \d+ .*minimum achievable time"):
        filter_cycles([cycle])
    fr = filter_cycles([cycle], stretch=True)
    assert fr.relaxations and all(d["relaxed_budget_s"] > d["budget_s"] for d in fr.relaxations)
    assert fr.result.ok and fr.filtered_report.followable


def test_unknown_cycle_name_suggests(capsys):
    with pytest.raises(InputError, match="did you mean 'manhattan'"):
        resolve_cycle("manhatan")
    assert main(["cycles"]) == 0
    out = capsys.readouterr().out
    assert "braunschweig" in out and "bus_tum" not in out


# ---------------------------------------------------------------------------- files as spreadsheets save them

_PLAIN = "time_s,speed_kmh\n0,0\n1,5.5\n2,12\n3,0\n"


@pytest.mark.parametrize("data", [
    b"\xef\xbb\xbf" + _PLAIN.replace("\n", "\r\n").encode(),  # UTF-8 byte-order mark, CRLF
    b"time [s];speed [km/h]\r\n0;0\r\n1;5,5\r\n2;12\r\n3;0\r\n",  # ';' and decimal commas
    b"Time (s),Vehicle speed (km/h),note\n0,0,a\n1,5.5,b\n2,12,\n3,0,\n",  # units in brackets, a column more
    b"sep=;\ntime_s;speed_kmh\n0;0\n1;5,5\n2;12\n3;0\n",  # Excel's separator line
    "\ufefftime [s]\tspeed [km/h]\r\n0\t0\r\n1\t5,5\r\n2\t12\r\n3\t0\r\n".encode("utf-16-le"),  # "Unicode text"
    b"time_s,speed_mps\n0,0\n1,1.5277777777777777\n2,3.3333333333333335\n3,0\n",  # m/s
], ids=["bom-crlf", "semicolon-decimal-comma", "brackets", "sep-line", "utf16-tabs", "mps"])
def test_spreadsheet_files_are_read(tmp_path, data):
    f = tmp_path / "saved.csv"
    f.write_bytes(data)
    c = read_cycle(f)
    assert np.allclose(c.time_s, [0, 1, 2, 3]) and np.allclose(c.speed_mps * 3.6, [0, 5.5, 12, 0])


@pytest.mark.parametrize("data, shown", [
    (b"time,speed\n0,0\n1,5\n", "found 'time', 'speed' (separator ','); 'time' has no unit, known for time: s, sec"),
    (b"Zeit [s];Tempo [km/h]\n0;0\n", "found 'Zeit [s]', 'Tempo [km/h]' (separator ';')"),
    ("\u200btime_s,speed_kmh\n0,0\n".encode(), "found '\\u200btime_s', 'speed_kmh'"),  # the invisible is shown
    (b"time [min],speed [km/h]\n0,0\n", "'time [min]' has the unit 'min', known for time: s, sec"),
    (b"time_s,speed_kmh\n0,0\n1,5,5\n", "line 3: 3 values '1,5,5' under 2 headings; decimal commas need ';'"),
    (b"time_s,speed_kmh\n0,0\n1,5\xb0\n", "not a text CSV file (byte 0xb0 at offset 24 is not UTF-8)"),
])
def test_unreadable_files_say_what_was_found(tmp_path, data, shown):
    f = tmp_path / "saved.csv"
    f.write_bytes(data)
    with pytest.raises(InputError) as exc:
        read_cycle(f)
    assert str(exc.value).startswith(f"{f}: ") and shown in str(exc.value)


def test_spreadsheet_stops_file(tmp_path):
    f = tmp_path / "stops.csv"
    f.write_bytes(b"\xef\xbb\xbfStop position [m];Dwell time (s)\r\n0;0\r\n512,5;20\r\n900;\r\n")
    pos, dwell = read_stops(f)
    assert pos.tolist() == [0.0, 512.5, 900.0] and dwell.tolist() == [0.0, 20.0, 0.0]


# ---------------------------------------------------------------------------- the Python API

def test_filter_cycle_in_one_call():
    import socp

    fr = socp.filter_cycle("manhattan", {"egu_power_max_kw": 150}, speed_margin_kmh=4)
    ref = filter_cycles([resolve_cycle("manhattan")], socp.vehicle(egu_power_max_kw=150),
                        options=CycleOptions(speed_margin_kmh=4))
    assert fr.result.ok and rel(fr.result.summary()["fuel_mj"], ref.result.summary()["fuel_mj"]) < TOL["round_off"]
    assert fr.cycle_route.route.name == "manhattan"
    with pytest.raises(InputError, match="filter_cycle: unknown key 'speed_margin'; did you mean 'speed_margin_kmh'"):
        socp.filter_cycle("manhattan", speed_margin=4)
    with pytest.raises(InputError, match="filter_cycle vehicle: unknown key 'egu_power_kw'"):
        socp.filter_cycle("manhattan", {"egu_power_kw": 150})


def test_the_filters_summary_ahead_is_its_summary():
    """``socp filter`` drives the recorded run and takes the sensitivities on threads beside
    the solve (``summary_ahead``): the same summary as asking for it afterwards."""
    from conftest import without_timings

    cycle = resolve_cycle(sorted(BUS_CYCLES)[0])
    ahead, plain = filter_cycles([cycle], summary_ahead=True), filter_cycles([cycle])
    assert ahead.result._reference_ahead is not None and plain.result._reference_ahead is None
    assert without_timings(ahead.summary()) == without_timings(plain.summary())


def test_a_fine_filter_starts_from_a_coarser_level_and_reaches_the_same_optimum(monkeypatch):
    """On a grid of more than ``CONTINUATION_MIN_NODES`` nodes the filter starts from a
    coarser level's optimum, as ``socp.solve`` does (Braunschweig at 1 m: 2 fine SCP solves
    instead of 5 from the recording); the table's reference is still the recording."""
    import socp.core.continuation as cont

    cycle = resolve_cycle(sorted(BUS_CYCLES)[0])
    direct = filter_cycles([cycle], ds=5.0)
    monkeypatch.setattr(cont, "CONTINUATION_MIN_NODES", 200)
    continued = filter_cycles([cycle], ds=5.0)
    assert direct.result.coarse is None and continued.result.coarse is not None
    assert continued.result.ok and direct.result.ok
    assert continued.result.iterations < direct.result.iterations
    a, b = continued.summary(), direct.summary()
    assert rel(a["fuel_mj"], b["fuel_mj"]) < TOL["scp_from_another_start"]
    assert a["reference"] == b["reference"]  # the recorded driving, driven exactly
    np.testing.assert_array_equal(continued.result.reference_v_mps, direct.result.reference_v_mps)
