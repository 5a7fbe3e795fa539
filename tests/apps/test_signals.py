"""Traffic signals passed on green (issue 15, part 2): the route 91 trip with its measured
stops and signals, routes with [[signals]], the rows' tangents, and bad signal files."""

from pathlib import Path

import numpy as np
import pytest

import socp
from socp.apps.filtering import filter_cycle
from socp.errors import ScheduleError
from socp.io.outputs import write_filter_outputs
from socp.model import InputError, Route, SignalPlan, Signals, make_grid, read_signals, route_from_mapping

from conftest import SHARED_CYCLES, TOL

R91 = SHARED_CYCLES / "bus_tum_route91_measured.csv"
R91_STOPS = SHARED_CYCLES / "bus_tum_route91_measured_stops.csv"
R91_SIGNALS = SHARED_CYCLES / "bus_tum_route91_measured_signals.csv"
need_r91 = pytest.mark.skipif(not R91_SIGNALS.exists(), reason="the TUM route 91 data is not beside the checkout")

# A 1 Hz cycle places the bus only to within the drift of its speed integral (measured on
# route 91: at most 1.0 m over 5.97 km): a bus passes a signal when the cycle's distance
# is this far beyond it.
DRIFT_M = 1.5


def _green(table: np.ndarray, i: int, t: float) -> bool:
    """Straight from the file's fields: green from t_first + n (green + red), n >= 0."""
    _, first, green, red = table[i]
    if t < first:
        return False
    return (t - first) % (green + red) <= green


def _crossings_s(time_s, speed_mps, positions):
    """When a 1 Hz cycle's trapezoid distance first exceeds each position (+ DRIFT_M)."""
    s = np.concatenate([[0.0], np.cumsum(0.5 * (speed_mps[1:] + speed_mps[:-1]) * np.diff(time_s))])
    out = []
    for p in positions + DRIFT_M:
        k = int(np.flatnonzero(s > p)[0])
        out.append(float(np.interp(p, s[k - 1:k + 1], time_s[k - 1:k + 1])))
    return np.array(out)


@pytest.fixture(scope="module")
def route91(tmp_path_factory):
    fr = filter_cycle(str(R91), stops=str(R91_STOPS), signals=str(R91_SIGNALS), ds=10.0)
    out = tmp_path_factory.mktemp("r91")
    write_filter_outputs(fr, out)
    return fr, out


@need_r91
def test_route91_every_signal_is_passed_on_green_in_the_filtered_1hz_cycle(route91):
    fr, out = route91
    res = fr.result
    assert res.ok, res.status
    check = {c.name: c for c in res.optimum.verification.checks}["signals passed on green"]
    assert check.ok and check.violation == 0.0
    table = np.loadtxt(R91_SIGNALS, delimiter=",", skiprows=1)
    # the 1 Hz cycle as written to disk, read back
    cyc = np.loadtxt(out / "cycle.csv", delimiter=",", skiprows=1)
    t, v = cyc[:, 0], cyc[:, 1] / 3.6
    passing = _crossings_s(t, v, table[:, 0])
    for i, tp in enumerate(passing):
        assert _green(table, i, tp), f"signal {i + 1} at {table[i, 0]:g} m passed at {tp:.2f} s, on red"
    # and the written cycle is followable: the filtered cycle is drivable as well
    assert fr.filtered_report.followable
    # the recorded trip stands at red signals: the filter halts at some, passes others
    rows = res.signal_report.signals
    assert len(rows) == table.shape[0]
    halted = [r for r in rows if r.stopped]
    assert 0 < len(halted) < len(rows)
    for r in halted:  # the 1 Hz cycle stands within its drift of the line for the wait
        s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
        standing = (v == 0) & (np.abs(s - r.position_m) < DRIFT_M)
        assert np.sum(standing) >= int(r.wait_s) - 1


@need_r91
def test_route91_price_of_the_signals(route91):
    fr, _ = route91
    rep = fr.result.signal_report.summary()
    # the optimum without signals is a relaxation: with them the fuel can only rise
    assert rep["objective_mj"] >= rep["objective_without_signals_mj"] * (1 - 1e-9)
    assert fr.result.summary(reference=False)["fuel_mj"] > rep["without_signals"]["fuel_mj"]
    # the timetable is the recorded trip's own: the filtered cycle lasts as long
    assert abs(fr.filtered.duration_s - fr.cycle_route.cycles[0].duration_s) <= 1.0


@need_r91
def test_route91_outputs_list_every_signal(route91):
    fr, out = route91
    lines = (out / "signals.csv").read_text().splitlines()
    assert lines[0].split(",")[:3] == ["signal", "position_m", "window"]
    assert len(lines) == 14
    assert (out / "signals.png").stat().st_size > 10_000


def _line_with_signal(first_green, green, red, budget=90.0, **extra):
    return route_from_mapping({
        "name": "signal line",
        "stops": [{"position_m": 0.0}, {"position_m": 800.0, "max_time_s": budget}],
        "speed_limit": {"position_m": [0.0], "kmh": [50.0]},
        "signals": [{"position_m": 400.0, "t_first_green_s": first_green, "green_s": green, "red_s": red, **extra}],
    })


def test_a_route_file_signal_is_passed_on_green():
    # green 50-60 s, 150-160 s: the optimum without the signal passes near 45 s (budget
    # 90 s), so the bus must pass later, in the aimed part of the window
    route = _line_with_signal(50.0, 10.0, 90.0)
    res = socp.solve(route, ds=10.0)
    assert res.ok
    row = res.signal_report.signals[0]
    assert 50.0 <= row.passing_time_s <= 60.0
    free = res.signal_report.summary()["without_signals"]
    assert res.summary(reference=False)["fuel_mj"] >= free["fuel_mj"] * (1 - 1e-9)


def test_a_halt_at_red_when_the_window_is_late():
    # first green at 150 s: crawling 400 m for 150 s costs the hybrid 25 kW of idle fuel
    # all the way; halting at the line costs none while it stands (measured: 6.16 MJ
    # against 7.82 MJ passing); the choice records both trials
    route = _line_with_signal(150.0, 10.0, 190.0, budget=220.0)
    res = socp.solve(route, ds=10.0)
    assert res.ok
    row = res.signal_report.signals[0]
    assert row.stopped and row.wait_s > 30
    assert 150.0 <= row.passing_time_s <= 160.0
    assert res.grid.route.signal_stop.sum() == 1
    passing = {t.why: t.objective_mj for t in res.signal_report.trials}["signal 1: pass instead of halting"]
    assert passing > res.signal_report.objective_mj


def test_passing_wins_where_halting_costs_a_hard_start():
    # green at 70-78 s, budget 110 s: a halt leaves 400 m for 39 s from standstill
    route = _line_with_signal(70.0, 8.0, 92.0, budget=110.0)
    res = socp.solve(route, ds=10.0)
    assert res.ok
    row = res.signal_report.signals[0]
    assert not row.stopped and 70.0 <= row.passing_time_s <= 78.0 and row.speed_kmh > 20


def test_no_reachable_green_window_names_the_signal():
    # green 0-5 s and from 300 s: the bus cannot reach 400 m in 5 s nor wait past 300 s
    route = _line_with_signal(0.0, 5.0, 295.0)
    with pytest.raises(ScheduleError, match=r"signal 1 at 400 m: no green window"):
        socp.solve(route, ds=10.0)


def test_the_verification_flags_a_pass_on_red():
    route = _line_with_signal(50.0, 10.0, 90.0)
    # the same route solved without signal rows: its bus passes at red
    from socp.core.scp import ScpSolver

    res = ScpSolver(make_grid(route, 10.0), socp.Vehicle()).run()
    assert res.converged and not res.verified
    failed = [c.name for c in res.optimum.verification.failed()]
    assert failed == ["signals passed on green"]


def test_earliest_passing_row_is_a_valid_bound_at_any_reference():
    """The tangent row bounds the true time to the signal from below at every point, and
    equals it at the reference; numba and numpy agree."""
    from socp.assemble import build_scp_problem
    from socp.assemble.kernels import update_numba, update_numpy

    route = _line_with_signal(50.0, 10.0, 90.0)
    planned = route.with_signal_plan(SignalPlan(window=(0,), halt=(False,), tangent=(True,)))
    grid = make_grid(planned, 10.0)
    rng = np.random.default_rng(3)
    veh = socp.Vehicle()
    exact_checked = 0
    for trial in range(5):
        v_ref = rng.uniform(1.0 if trial == 0 else 0.5, 14.0, grid.n_nodes)
        v_ref[grid.is_stop] = 0.0
        prob = build_scp_problem(grid, veh, v_ref)
        spec = prob.update.signal
        a_np, b_np, p_np = prob.A.data.copy(), prob.b.copy(), prob.P.data.copy()
        update_numpy(prob.update, v_ref, a_np, b_np, p_np)
        a_nb, b_nb, p_nb = prob.A.data.copy(), prob.b.copy(), prob.P.data.copy()
        update_numba(prob.update, v_ref, a_nb, b_nb, p_nb)
        assert np.allclose(a_np, a_nb, rtol=TOL["kernel_twin"], atol=0) and np.allclose(b_np, b_nb, rtol=TOL["kernel_twin"])
        row = int(spec.row[0])
        A = prob.A.tocsr()
        lay = prob.layout
        node = int(grid.signal_nodes[0])
        depart = planned.timetable_departures_s()[0]
        a = planned.signal_windows_s()[0, 0]
        for k, v in enumerate([v_ref] + [rng.uniform(0.3, 14.0, grid.n_nodes) for _ in range(20)]):
            v = v.copy()
            v[grid.is_stop] = 0.0
            x = np.zeros(prob.n)
            x[lay.z] = v[lay.free_nodes] ** 2
            # row: A x <= b  <=>  bound(x) >= a - D; with b = bound_const - (a - D):
            bound = (prob.b[row] - A[row] @ x) + (a - depart)
            true = np.sum(2 * grid.ds_m[:node] / (v[:node] + v[1:node + 1]))
            assert bound <= true * (1 + 1e-12)
            if k == 0:
                exact = np.all(v_ref[1:node + 1] >= 1.0)  # the tangent is taken at the floored speed
                if exact:
                    assert bound == pytest.approx(true, rel=1e-12)
                    exact_checked += 1
    assert exact_checked >= 1


@pytest.mark.parametrize("text, match", [
    ("signal_position_m,t_first_green_s,green_s,red_s\n110,96.7,52,98\n90,10,20,30\n", r"line 3: signal positions must increase"),
    ("signal_position_m,t_first_green_s,green_s,red_s\n110,96.7,0,98\n", r"line 2: green_s must be > 0"),
    ("signal_position_m,t_first_green_s,green_s,red_s\n110,abc,52,98\n", r"line 2: '110,abc,52,98' is not four numbers"),
    ("signal_position_m,t_first_green_s,green_s,red_s\n110,-3,52,98\n", r"line 2: t_first_green_s must be >= 0"),
    ("signal_position_m,green_s,red_s\n110,52,98\n", r"header must be 'signal_position_m,t_first_green_s,green_s,red_s'"),
    ("signal_position_m,t_first_green_s,green_s,red_s\n", r"no signals under the header"),
])
def test_bad_signal_files_are_one_line_errors_naming_the_row(tmp_path, text, match):
    path = tmp_path / "signals.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as exc:
        read_signals(path)
    assert "\n" not in str(exc.value) and str(path) in str(exc.value)


def test_a_signal_outside_the_route_or_at_a_stop_is_refused(tmp_path):
    path = tmp_path / "signals.csv"
    path.write_text("signal_position_m,t_first_green_s,green_s,red_s\n100,0,30,30\n900,0,30,30\n")
    with pytest.raises(InputError, match=r"line 3: the signal at 900 m lies outside"):
        Route(stop_positions_m=[0, 800], budget_s=[90], speed_limit_positions_m=[0], speed_limit_mps=[14],
              signals=read_signals(path))
    with pytest.raises(InputError, match=r"signals\[0\]: the signal at 800 m stands at a stop"):
        route_from_mapping({"stops": [{"position_m": 0}, {"position_m": 800, "max_time_s": 90},
                                      {"position_m": 1600, "max_time_s": 90}],
                            "speed_limit": {"position_m": 0, "kmh": 50},
                            "signals": [{"position_m": 800, "t_first_green_s": 0, "green_s": 30, "red_s": 30}]})
    with pytest.raises(InputError, match=r"signals\[0\]: green_s is missing"):
        route_from_mapping({
            "stops": [{"position_m": 0}, {"position_m": 800, "max_time_s": 90}],
            "speed_limit": {"position_m": 0, "kmh": 50},
            "signals": [{"position_m": 400, "t_first_green_s": 0, "red_s": 30}]})


def test_green_windows_follow_the_definition():
    sig = Signals([100.0], [30.0], [20.0], [40.0])
    assert sig.window(0, 0) == (30.0, 50.0) and sig.window(0, 2) == (150.0, 170.0)
    assert sig.outside_s(0, 10.0) == 20.0  # red before the first green
    assert sig.outside_s(0, 95.0) == 0.0 and sig.outside_s(0, 111.0) == 1.0
    assert sig.windows_meeting(0, 45.0, 95.0) == [0, 1]


def test_tangent_rows_reach_the_optimum_of_the_time_rows():
    """Both ways of writing the earliest passing (on dt, exact where the time cone is
    tight; with tangents, valid at any reference) reach one optimum on the example line."""
    import dataclasses

    from socp.core.scp import ScpSolver
    from socp.core.signals import objective_mj, timed_reference

    route = socp.load_route(Path(__file__).resolve().parents[2] / "examples" / "signal_line.toml")
    free = socp.solve(dataclasses.replace(route, signals=None), ds=10.0)
    results = []
    for tangent in (False, True):
        planned = route.with_signal_plan(SignalPlan(window=(0, 2), halt=(False, False), tangent=(tangent, tangent)))
        grid = make_grid(planned, 10.0)
        # tangents need a reference on time: at the free optimum's speeds they cannot
        # certify the 58 s the bus must take to the first signal (at most twice its time)
        v_ref = timed_reference(grid, free, np.array([70.0, 170.0]))
        res = ScpSolver(grid, socp.Vehicle(), v_ref=v_ref).run(max_iterations=60)
        assert res.ok, res.status
        results.append(res)
    assert {c.name for c in results[1].optimum.verification.checks} >= {"signals passed on green"}
    assert objective_mj(results[1]) == pytest.approx(objective_mj(results[0]), rel=1e-4)


def test_the_wait_at_a_halt_drains_the_battery_with_the_auxiliary_load():
    """A hybrid with 10 kW of auxiliaries halts at red (driving costs idle fuel): the wait
    drains the battery, the convex problem prices it (its driving-time part on the dt
    columns) as the exact re-drive counts it, and the auxiliary energy includes it."""
    from socp.core.signals import objective_mj

    hybrid = socp.vehicle(auxiliary_power_kw=10.0)
    route = _line_with_signal(150.0, 10.0, 190.0, budget=220.0)
    res = socp.solve(route, hybrid, ds=10.0)
    assert res.ok
    row = res.signal_report.signals[0]
    assert row.stopped and row.wait_s > 30
    s = res.summary(reference=False)
    assert objective_mj(res) == pytest.approx(s["fuel_mj"], rel=1e-5)
    # on its timetable the bus stands at the halt and, for what is left, at the last stop:
    # the auxiliaries run for the whole 220 s
    assert s["total_time_s"] == pytest.approx(220.0, rel=1e-9)
    assert s["auxiliary_energy_kwh"] == pytest.approx(10.0 * 220.0 / 3600, rel=1e-9)
    # the same halt without auxiliaries: the wait's drain is what the fuel pays for
    quiet = socp.solve(route, socp.Vehicle(), ds=10.0)
    assert quiet.signal_report.signals[0].stopped
    assert s["fuel_mj"] > quiet.summary(reference=False)["fuel_mj"] + 10e3 * row.wait_s / 1e6


def test_a_battery_bus_with_auxiliaries_crawls_rather_than_waits():
    """Standing costs a battery-electric bus its auxiliary load as driving does, and a stop
    costs kinetic energy: pricing the wait makes it pass (halting was tried and lost)."""
    from socp.core.signals import objective_mj

    bev = socp.vehicle(powertrain="battery-electric", auxiliary_power_kw=10.0)
    chosen = socp.solve(_line_with_signal(150.0, 10.0, 190.0, budget=220.0), bev, ds=10.0)
    assert chosen.ok and not chosen.signal_report.signals[0].stopped
    halts = [t for t in chosen.signal_report.trials if t.plan.startswith("1:halt") and t.objective_mj is not None]
    assert halts and all(t.objective_mj > objective_mj(chosen) for t in halts)


@pytest.mark.parametrize("powertrain, halt", [("series-hybrid", True), ("battery-electric", False),
                                              ("plug-in-series", True), ("fuel-cell", False)])
def test_same_convex_problem_as_the_cvxpy_peer_with_signals(powertrain, halt):
    """One SCP iteration's convex problem with green windows (and a halt whose wait drains
    the battery): the hand assembly and the independent CVXPY formulation agree."""
    cvxpy_model = pytest.importorskip("peer_cvxpy")
    from socp.assemble import build_scp_problem
    from socp.core.conic import ConicSolver
    from socp.core.reference import initial_reference

    veh = socp.vehicle(powertrain=powertrain, auxiliary_power_kw=12.0)
    if halt:  # green at 150 s: a halt at 400 m, leaving at 151 s
        planned = _line_with_signal(150.0, 10.0, 190.0, budget=220.0).with_signal_plan(
            SignalPlan(window=(0,), halt=(True,)))
    else:
        route = socp.load_route(Path(__file__).resolve().parents[2] / "examples" / "signal_line.toml")
        planned = route.with_signal_plan(SignalPlan(window=(0, 2), halt=(False, False)))
    grid = make_grid(planned, 10.0)
    v_ref = initial_reference(grid, veh)
    ours = ConicSolver(build_scp_problem(grid, veh, v_ref)).solve()
    assert ours.solved
    theirs, _ = cvxpy_model.solve(grid, veh, v_ref)
    assert abs(ours.objective - theirs) / abs(theirs) < TOL["fuel_vs_cvxpy"]
    # (the halt waits about 60 s: 12 kW of auxiliaries over it are 0.7 MJ, far above the
    # tolerance, so a wait drain left out on either side would be seen)


def test_a_sweep_solves_a_route_with_signals_each_case_on_green():
    """Sweeps and sizing take routes with signals (issue 26): each case chooses its windows,
    or reuses its neighbour's when they still solve; the DP check still refuses them."""
    from socp.apps.dp import solve_dp
    from socp.apps.sweep import sweep
    from socp.apps.sweep.cases import route_spec
    from socp.apps.sweep.worker import clear_cache, solve_on_route

    line = Path(__file__).resolve().parents[2] / "examples" / "signal_line.toml"
    rows = sweep({"mass_kg": [14000, 16000]}, [str(line)], ds=10.0, workers=0, frame=False)
    assert [r["status"] for r in rows] == ["optimal", "optimal"]
    assert rows[1]["fuel_mj"] > rows[0]["fuel_mj"]  # heavier, same windows or not: more fuel
    clear_cache()  # the sizing's path: two sizes one after the other on one worker
    spec = route_spec(str(line))
    first = solve_on_route(spec, 10.0, socp.vehicle(mass_kg=14000))
    second = solve_on_route(spec, 10.0, socp.vehicle(mass_kg=14500))
    assert first.ok and second.ok
    assert second.signal_report.trials[0].why == "the neighbouring case's windows"
    for res in (first, second):
        check = {c.name: c for c in res.optimum.verification.checks}["signals passed on green"]
        assert check.ok and all(r.outside_green_s == 0.0 for r in res.signal_report.signals)
    assert second.summary(reference=False)["fuel_mj"] == pytest.approx(rows[0]["fuel_mj"], rel=0.05)
    with pytest.raises(InputError, match=r"the DP check does not model traffic signals"):
        solve_dp(socp.load_route(line), ds=10.0)
