"""Traffic signals at scale (issue 26): the windows chosen as a whole (a shortest path over
the reachable (signal, window, pass or halt)), its reachable spans as true bounds, refusals
true of the road, figures per route interval, and a measured trip with 39 signals."""

import itertools

import numpy as np
import pytest

import socp
from socp.apps.signals.paths import Choice, Unreachable, choose, options
from socp.apps.signals.reach import reach
from socp.apps.signals.search import SignalWindowError
from socp.model import SignalPlan, route_from_mapping

from conftest import SHARED_CYCLES
from signal_lines import signal_line as signal_route  # bench/, on the tests' path (conftest)


def _earliest_feasible(where, plan: SignalPlan) -> bool:
    """The plan checked on its own, with nothing of paths.py: each signal met as early as
    the pieces' minimum times allow (the earliest is the best start for all that follows)."""
    sig = where.route.signals
    t = None
    for i in range(sig.n):
        j, h = where.interval[i], int(plan.halt[i])
        a, b = sig.aimed_window(i, plan.window[i])
        if where.first[i]:
            arrive = where.depart_s[j] + where.before_s[i, 1, h]
        else:
            arrive = t + where.before_s[i, int(plan.halt[i - 1]), h]
        if plan.halt[i]:
            if arrive > a or not where.depart_s[j] < a < where.deadline_s[j]:
                return False
            t = a
        else:
            t = max(arrive, a)
            if t > b:
                return False
        if where.last[i] and t + where.after_s[i, h] > where.deadline_s[j]:
            return False
    return True


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5, 6])
def test_the_shortest_path_finds_a_plan_exactly_when_one_exists(seed):
    """Every plan of a 4-signal line enumerated (each signal's windows in its interval's
    time, passed or halted at) against the shortest path's answer."""
    route = signal_route(4, spacing_m=200.0, seed=seed, stop_every=4, pace_kmh=rng_pace(seed))
    where = reach(route, socp.Vehicle(), 10.0)
    target = np.linspace(20.0, 80.0, 4)
    choice = choose(where, target)
    each = [[(o.window, o.halt) for o in options(where, i)] for i in range(4)]
    feasible = [SignalPlan(window=tuple(w for w, _ in p), halt=tuple(h for _, h in p))
                for p in itertools.product(*each)]
    feasible = [p for p in feasible if _earliest_feasible(where, p)]
    assert isinstance(choice, Choice) == bool(feasible)
    if feasible:
        assert _earliest_feasible(where, choice.plan)
        # its aimed times meet the plan: inside each window (a halt at its start), piece by piece
        sig = route.signals
        for i in range(4):
            a, b = sig.aimed_window(i, choice.plan.window[i])
            assert (choice.aim_s[i] == a) if choice.plan.halt[i] else (a - 1e-9 <= choice.aim_s[i] <= b + 1e-9)
            if i:
                need = where.before_s[i, int(choice.plan.halt[i - 1]), int(choice.plan.halt[i])]
                assert choice.aim_s[i] - choice.aim_s[i - 1] >= need - 1e-9


def rng_pace(seed: int) -> float:
    return 12.0 + 3.0 * seed  # tight (some seeds have no plan at all) to easy


def test_forty_signals_every_150_m_get_a_plan():
    route = signal_route(40, green_at_pace=True)
    where = reach(route, socp.Vehicle(), 10.0)
    choice = choose(where, np.zeros(40))  # targets far off: every choice must still be consistent
    assert isinstance(choice, Choice)
    assert _earliest_feasible(where, choice.plan)


@pytest.fixture(scope="module")
def line():
    return socp.solve(signal_route(6, stop_every=3, pace_kmh=18.0, green_at_pace=True), ds=10.0)


def test_a_line_with_a_signal_every_150_m_is_passed_on_green(line):
    assert line.ok, line.status
    rows = line.signal_report.signals
    assert len(rows) == 6 and all(r.outside_green_s == 0.0 for r in rows)
    check = {c.name: c for c in line.optimum.verification.checks}["signals passed on green"]
    assert check.ok


def test_the_reachable_spans_bound_the_verified_optimum(line):
    """The pieces' minimum times are lower bounds: the verified optimum drives no piece
    faster (its exact segment times, between the passing times of the signals)."""
    route = line.grid.route.without_signal_plan()
    where = reach(route, line.vehicle, 10.0)
    plan = line.grid.route.signal_plan
    t = np.array([r.passing_time_s for r in line.signal_report.signals])
    wait = np.array([r.wait_s for r in line.signal_report.signals])
    for i in range(route.signals.n):
        h = int(plan.halt[i])
        arrive = t[i] - wait[i]
        if where.first[i]:
            assert arrive - where.depart_s[where.interval[i]] >= where.before_s[i, 1, h] - 1e-6
        else:
            assert arrive - t[i - 1] >= where.before_s[i, int(plan.halt[i - 1]), h] - 1e-6


def test_interval_times_are_per_route_interval_with_the_halts_wait():
    """A halt splits its interval in two pieces: ``interval_times_s`` keeps one entry per
    interval of the route (driving and the wait), ``piece_times_s`` the pieces' driving."""
    from test_signals import _line_with_signal

    res = socp.solve(_line_with_signal(150.0, 10.0, 190.0, budget=220.0), ds=10.0)  # halts, waits > 30 s
    assert res.ok
    (row,) = res.signal_report.signals
    assert row.stopped and row.wait_s > 30
    s = res.summary(reference=False)
    assert len(s["interval_times_s"]) == 1 and len(s["piece_times_s"]) == 2
    assert s["interval_times_s"][0] == pytest.approx(sum(s["piece_times_s"]) + row.wait_s, rel=1e-12)
    assert s["interval_times_s"][0] <= 220.0 * (1 + 1e-9)  # within the budget (what is left: stood at the end)
    assert s["driving_time_s"] == pytest.approx(sum(s["piece_times_s"]), rel=1e-12)


def test_a_window_out_of_reach_on_the_grid_only_is_not_called_unreachable():
    """The grid's fastest profile is slower than the road's: a green that ends between the
    two is refused on a coarse grid as the grid's doing, not the road's."""
    vehicle = socp.Vehicle()

    def line(green_to):
        return route_from_mapping({
            "name": "tight green", "stops": [{"position_m": 0.0}, {"position_m": 900.0, "max_time_s": 200.0}],
            "speed_limit": {"position_m": [0.0], "kmh": [50.0]},
            "signals": [{"position_m": 450.0, "t_first_green_s": 0.0, "green_s": green_to, "red_s": 1000.0}]})

    coarse = reach(line(100.0), vehicle, 30.0).before_s[0, 1, 0]
    fine = reach(line(100.0), vehicle, 30.0 / 4).before_s[0, 1, 0]
    assert fine < coarse - 0.05  # the finer grid reaches the signal sooner
    between = line(0.5 * (fine + coarse) + 1.0)  # its aimed window ends 1 s inside the green
    with pytest.raises(SignalWindowError, match=r"signal 1 at 450 m: .* on a grid of ds 7.5 m one can") as exc:
        socp.solve(between, vehicle, ds=30.0)
    assert exc.value.grid_only and exc.value.signal == 0
    with pytest.raises(SignalWindowError, match=r"checked on a grid of ds 7.5 m too") as exc:
        socp.solve(line(fine - 0.5 + 1.0), vehicle, ds=30.0)
    assert not exc.value.grid_only


R91 = SHARED_CYCLES / "bus_tum_route91_measured"


def _joined(n: int, folder):
    """Route 91's measured run driven ``n`` times end to end (clock and distance run on;
    each copy's signals shifted with it): a measured trip with 13 n signals and its stops."""
    cyc = np.loadtxt(f"{R91}.csv", delimiter=",", skiprows=1)
    stops = np.loadtxt(f"{R91}_stops.csv", delimiter=",", skiprows=1)
    sig = np.loadtxt(f"{R91}_signals.csv", delimiter=",", skiprows=1)
    period, length = cyc[-1, 0] + 1.0, stops[-1, 0]
    files = {"cycle": (np.vstack([cyc + [k * period, 0] for k in range(n)]), "time_s,speed_kmh"),
             "stops": (np.vstack([stops[:-1] + [k * length, 0] for k in range(n)] + [stops[-1:] + [(n - 1) * length, 0]]),
                       "stop_position_m,dwell_s"),
             "signals": (np.vstack([sig + [k * length, k * period, 0, 0] for k in range(n)]),
                         "signal_position_m,t_first_green_s,green_s,red_s")}
    for name, (table, header) in files.items():
        np.savetxt(folder / f"{name}.csv", table, delimiter=",", header=header, comments="", fmt="%.6f")
    return [str(folder / f"{name}.csv") for name in files]


@pytest.mark.slow
@pytest.mark.skipif(not R91.with_name(R91.name + "_signals.csv").exists(), reason="the route 91 data is not here")
def test_route91_three_times_over_39_signals_every_one_on_green(tmp_path):
    from socp.apps.filtering import filter_cycle
    from socp.io.outputs import write_filter_outputs
    from test_signals import _crossings_s, _green

    cycle, stops, signals = _joined(3, tmp_path)
    fr = filter_cycle(cycle, stops=stops, signals=signals, ds=10.0)
    assert fr.result.ok, fr.result.status
    rows = fr.result.signal_report.signals
    assert len(rows) == 39 and all(r.outside_green_s == 0.0 for r in rows)
    write_filter_outputs(fr, tmp_path / "out", plot=False)
    table = np.loadtxt(signals, delimiter=",", skiprows=1)
    written = np.loadtxt(tmp_path / "out" / "cycle.csv", delimiter=",", skiprows=1)
    for i, tp in enumerate(_crossings_s(written[:, 0], written[:, 1] / 3.6, table[:, 0])):
        assert _green(table, i, tp), f"signal {i + 1} at {table[i, 0]:g} m crossed at {tp:.2f} s, on red"
    assert fr.filtered_report.followable
    # the price as on one run (+7.9 %: the copies are alike)
    rep = fr.result.signal_report
    assert rep.objective_mj / rep.objective_without_mj - 1 < 0.085


@pytest.mark.slow
@pytest.mark.parametrize("folder", ["hybrid_signal_not_converged", "fuel_cell_not_converged"])
def test_the_campaigns_signal_reproducers_solve_every_signal_on_green(folder):
    """Random routes of the reliability campaign (tests/data/, from ../shared/reproducers),
    at ds 5. The hybrid's first plan (window 4) ends not verified as the same route without
    its signal does on its timetable at ds 5 (the core's, not the search's): a halt solves."""
    from conftest import DATA

    route = socp.load_route(DATA / folder / "route.toml")
    res = socp.solve(route, socp.load_vehicle(DATA / folder / "vehicle.toml"), ds=5.0)
    assert res.ok, res.status
    check = {c.name: c for c in res.optimum.verification.checks}["signals passed on green"]
    assert check.ok and all(r.outside_green_s == 0.0 for r in res.signal_report.signals)
