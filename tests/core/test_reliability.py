"""Every input ends in a verified result or one of the package's own errors (issue 5)."""

import os

import numpy as np
import pytest
from conftest import DATA
from hypothesis import HealthCheck, event, given, settings
from picks import seeded_cases, strategy

import socp
from socp.model import InputError, Route, Vehicle, load_route, make_grid, route_from_mapping
from socp.core.conic import ConicSolver
from socp.errors import InfeasibleError, ScheduleError, SocpError, SolverError
from socp.core.reference import initial_reference, minimum_time_profile
from socp.core.scp import ScpSolver
from socp.core.verify import REL_TOL

KMH = 1 / 3.6
SEED = 2026_12_18  # the default run's cases (tests/picks.py)


def routes(pick):
    n = pick.integers(1, 30)
    lengths = pick.floats_list(50, 5000, n)
    stops = np.concatenate([[0.0], np.cumsum(lengths)])
    n_lim = pick.integers(1, 8)
    lim_pos = np.sort(np.concatenate([[0.0], pick.floats_list(0, stops[-1], n_lim - 1)]))
    lim_pos = np.unique(lim_pos)
    kmh = np.array([pick.sampled_from(range(10, 101, 10)) for _ in range(lim_pos.size)])
    n_gr = pick.integers(0, 6)
    grade = None
    if n_gr:
        gp = np.unique(np.sort(pick.floats_list(0, stops[-1], n_gr)))
        gv = np.array(pick.floats_list(-8, 8, gp.size))
        grade = (gp, gv)
    # budgets from impossible to generous: a factor on the minimum time (set in _check_case)
    factor = np.array(pick.floats_list(1.0, 3.0, n))
    if pick.booleans():  # one interval with a budget below its minimum time
        factor[pick.integers(0, n - 1)] = pick.floats(0.5, 0.99)
    budget = factor * 1e3
    dwell = np.array(pick.floats_list(0, 30, n + 1))
    return Route(stop_positions_m=stops, budget_s=budget, dwell_s=dwell, speed_limit_positions_m=lim_pos,
                 speed_limit_mps=kmh * KMH, grade_positions_m=None if grade is None else grade[0],
                 grade_percent=None if grade is None else grade[1], name="random")


def vehicles(pick):
    kwh = 3.6e6
    e_min = pick.floats(0.05, 0.5)
    return Vehicle(
        mass_kg=pick.floats(10000, 20000),
        egu_power_max_w=pick.floats(80e3, 250e3),
        battery_power_max_w=pick.floats(30e3, 150e3),
        battery_power_min_w=-pick.floats(30e3, 150e3),
        battery_energy_min_j=e_min * kwh,
        battery_energy_max_j=(e_min + pick.floats(0.2, 3.0)) * kwh,
        em_power_max_w=pick.floats(120e3, 250e3),
    )


def _check_case(route, vehicle):
    ds = max(10.0, route.length_m / 1500)
    _, t_min = minimum_time_profile(make_grid(route, ds), vehicle)
    factor = route.budget_s / 1e3
    route = route.with_budgets(np.where(np.isfinite(t_min), factor * t_min, route.budget_s))
    try:
        result = socp.solve(route, vehicle, ds=ds)
    except (InputError, SocpError) as exc:
        assert str(exc)  # a message, never an empty error
        if os.environ.get("SOCP_PROPERTY_LOG"):
            with open(os.environ["SOCP_PROPERTY_LOG"], "a") as f:
                f.write(f"{type(exc).__name__}: {exc}\n")
        return type(exc).__name__
    ver = result.optimum.verification
    assert result.verified == (result.optimum.drivable and ver is not None and ver.ok)
    if result.converged or result.status == "optimal":
        assert ver is not None
    if result.status == "optimal":
        assert result.converged and result.verified and result.ok
        s = result.summary()
        # within the verification's own tolerances (socp.verify.REL_TOL of the largest value)
        assert np.all(np.array(s["interval_times_s"]) <= route.budget_s + REL_TOL * route.budget_s.max())
        assert np.all(result.speed_mps <= result.grid.v_max_mps + REL_TOL * result.grid.v_max_mps.max())
    else:
        assert not result.ok
    return result.status


def _property(examples):
    return settings(deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True,
                    max_examples=examples, database=None)


def _random_cases(examples: int, seeded: bool = True) -> list[str]:
    """The outcome of each of ``examples`` random routes and vehicles: seeded (the same cases
    whatever is installed, ``tests/picks.py``) or drawn by hypothesis (derandomized)."""
    if seeded:
        return [_check_case(route, vehicle)
                for route, vehicle in seeded_cases(lambda pick: (routes(pick), vehicles(pick)), examples, SEED)]
    outcomes = []

    @_property(examples)
    @given(strategy(routes), strategy(vehicles))
    def run(route, vehicle):
        outcomes.append(_check_case(route, vehicle))
        event(outcomes[-1])

    run()
    return outcomes


# Half the routes carry one budget below its interval's minimum time (a ScheduleError by
# design), and random vehicles may lack the power or battery for the rest. Measured
# 2026-12-18: the 6 seeded examples (the same whatever is installed), 3 optimal (2
# ScheduleError, 1 InfeasibleError); 300 hypothesis examples (derandomized, which holds for
# one hypothesis release only: 6.175 and 6.177 draw other cases), 167 optimal (81
# ScheduleError, 51 InfeasibleError, 1 not verified). A regression that loses one optimum fails.
MIN_OPTIMAL_SHARE = 3 / 6
MANY_MIN_OPTIMAL_SHARE = 167 / 300


def test_random_routes_and_vehicles():
    outcomes = _random_cases(int(os.environ.get("SOCP_PROPERTY_EXAMPLES", "6")))
    assert outcomes.count("optimal") / len(outcomes) >= MIN_OPTIMAL_SHARE, outcomes


@pytest.mark.slow
def test_random_routes_and_vehicles_many():
    outcomes = _random_cases(300, seeded=False)
    assert outcomes.count("optimal") / len(outcomes) >= MANY_MIN_OPTIMAL_SHARE, outcomes


# -- edge cases -------------------------------------------------------------------------

def _one(length=800.0, budget=90.0, kmh=50.0, grade=0.0):
    return route_from_mapping({
        "stops": [{"position_m": 0.0}, {"position_m": length, "max_time_s": budget}],
        "speed_limit": {"position_m": [0.0], "kmh": [kmh]},
        "grade": {"position_m": [0.0], "percent": [grade]},
    })


def test_single_interval_route():
    r = socp.solve(_one(), ds=10.0)
    assert r.ok and r.grid.n_intervals == 1


def test_interval_shorter_than_two_nodes_solves():
    r = route_from_mapping({
        "stops": [{"position_m": 0.0}, {"position_m": 6.0, "max_time_s": 20.0}, {"position_m": 700.0, "max_time_s": 80.0}],
        "speed_limit": {"position_m": [0.0], "kmh": [50.0]},
    })
    res = socp.solve(r, ds=10.0)
    assert res.grid.ds_m[0] == pytest.approx(3.0)  # two segments of 3 m
    assert res.ok


def test_stop_between_nodes_is_put_on_a_node():
    r = route_from_mapping({
        "stops": [{"position_m": 0.0}, {"position_m": 333.3, "max_time_s": 60.0}, {"position_m": 1000.0, "max_time_s": 80.0}],
        "speed_limit": {"position_m": [0.0, 155.5], "kmh": [40.0, 50.0]},
    })
    g = make_grid(r, 10.0)
    assert np.isclose(g.s_m[g.stop_nodes[1]], 333.3)
    assert socp.solve(r, ds=10.0).ok


def test_empty_battery_window_is_an_input_error():
    with pytest.raises(InputError, match="battery energy window"):
        Vehicle(battery_energy_min_j=3.6e6, battery_energy_max_j=3.6e6)


def test_grade_too_steep():
    with pytest.raises(ScheduleError, match="cannot climb"):
        socp.solve(_one(grade=30.0, budget=500.0), ds=10.0)


def test_budget_exactly_at_minimum_time():
    route = _one()
    _, t_min = minimum_time_profile(make_grid(route, 10.0), Vehicle())
    tight = route.with_budgets(t_min)
    try:
        res = socp.solve(tight, ds=10.0)
    except InfeasibleError as exc:  # round-off may make the limit case infeasible: say so clearly
        assert "infeasible" in str(exc)
        return
    assert res.verified
    assert res.summary()["driving_time_s"] <= t_min[0] + 1e-3
    below = route.with_budgets(t_min * (1 - 1e-3))
    with pytest.raises(ScheduleError, match=r"interval 1 \(0 m ->"):
        socp.solve(below, ds=10.0)


def test_reference_making_first_problem_infeasible_recovers():
    route = load_route(DATA / "short_line.toml")
    g = make_grid(route, 10.0)
    slow = initial_reference(g, Vehicle()) * 0.3  # tangents then cut the speeds the budget needs
    res = socp.solve(route, ds=10.0, v_ref=slow)
    assert res.ok
    assert any("restarted from the automatic reference" in n for n in res.notes)


def test_not_converged_keeps_last_iterate():
    route = load_route(DATA / "short_line.toml")
    res = socp.solve(route, ds=10.0, max_iterations=2)
    assert not res.converged and res.status == "not converged" and not res.ok
    assert res.iterations == 2 and res.speed_mps.max() > 0
    assert res.summary()["converged"] is False


def test_solver_fault_is_retried_once_then_reported():
    route = load_route(DATA / "short_line.toml")
    g = make_grid(route, 10.0)
    # a user setting that cannot succeed: the retry keeps it, so the fault is reported
    with pytest.raises(SolverError) as exc:
        ScpSolver(g, Vehicle(), max_iter=2).run()
    assert exc.value.status == "MaxIterations"
    # a fault of the fast settings alone: the retry with Clarabel's defaults succeeds
    solver = ScpSolver(g, Vehicle())
    solver.solver.set_settings({"max_iter": 3})
    sol, v = solver.solve_convex()
    assert sol.solved and solver.solver.retries == 1


def test_results_are_written_atomically(tmp_path, monkeypatch):
    from socp.io import atomic

    target = tmp_path / "summary.json"
    target.write_text("old\n")

    class Boom(RuntimeError):
        pass

    def fail(*a, **k):
        raise Boom("disk full")

    real_fdopen = os.fdopen

    def fdopen(fd, *a, **k):
        f = real_fdopen(fd, *a, **k)
        f.write = fail
        return f

    monkeypatch.setattr(atomic.os, "fdopen", fdopen)
    with pytest.raises(Boom):
        atomic.write_text(target, "new\n")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]  # no temporary left


@pytest.mark.parametrize("text, message", [
    ("[vehicle]\nmass_kg = 'heavy'\n", "mass_kg must be a number"),
    ("mass_kg = 15000\nmass_kgs = 1\n", "did you mean 'mass_kg'"),
    ("mass_kg = -5\n", "mass_kg must be > 0"),
    ("decel_max_mps2 = nan\n", "decel_max_mps2 must be finite"),
])
def test_bad_vehicle_files(tmp_path, text, message):
    from socp.model import load_vehicle

    f = tmp_path / "v.toml"
    f.write_text(text)
    with pytest.raises(InputError, match=message):
        load_vehicle(f)


def test_settings_are_checked():
    route = load_route(DATA / "short_line.toml")
    with pytest.raises(ValueError, match="unknown Clarabel setting"):
        ConicSolver(socp.assemble.build_scp_problem(make_grid(route, 10.0), Vehicle(),
                                                initial_reference(make_grid(route, 10.0), Vehicle())), bogus=1)


def test_battery_limited_schedule_names_the_interval():
    """Budget above the (battery-blind) minimum time, but a small battery on a long climb
    cannot sustain it: the error says which interval lacks time, and about how much."""
    r = _one(length=4000.0, budget=1.0, kmh=60.0, grade=7.0)
    veh = Vehicle(battery_energy_min_j=0.1 * 3.6e6, battery_energy_max_j=0.3 * 3.6e6, egu_power_max_w=100e3)
    _, t_min = minimum_time_profile(make_grid(r, 10.0), veh)
    with pytest.raises(InfeasibleError, match=r"interval 1 \(0 m -> 4000 m\) needs about \d+\.\d s") as exc:
        socp.solve(r.with_budgets(t_min * 1.01), veh, ds=10.0)
    needed = float(str(exc.value).split("needs about ")[1].split(" s")[0])
    assert needed > t_min[0] * 1.01
    # and with that much time it is feasible
    assert socp.solve(r.with_budgets([needed * 1.05]), veh, ds=10.0).ok
