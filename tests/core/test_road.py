"""'Exactly drivable' on the road: checked against the route itself, independently of the
grid (issue 12). The node forces are recomputed here from the route's own grade points
and the vehicle's parameters, with a quadrature of our own, never socp's grid arrays."""

import numpy as np
import pytest
from conftest import DATA, TOL
from hypothesis import HealthCheck, given, settings
from picks import seeded_cases, strategy

import socp
from socp.errors import InfeasibleError, ScheduleError
from socp.model import InputError, Route, route_from_mapping

KMH = 1 / 3.6
GRADE_STEP = {  # the reproducer: 0 -> 8 % in 40 m
    "name": "grade-step",
    "stops": [{"position_m": 0.0}, {"position_m": 400.0, "max_time_s": 60.0}],
    "speed_limit": {"position_m": [0.0], "kmh": [50.0]},
    "grade": {"position_m": [0.0, 40.0], "percent": [0.0, 8.0]},
}
# of the limit: the claim is drivability to the verification's tolerance; the defect this
# guards against was a 15.9 % excess
FORCE_RTOL = TOL["verification"]


def _road(veh, route, s):
    g = np.interp(s, route.grade_positions_m, route.grade_percent) if route.grade_positions_m is not None else 0 * s
    a = np.arctan(g / 100)
    return veh.mass_kg * veh.gravity_mps2 * (veh.rolling_resistance * np.cos(a) + np.sin(a))


def independent_excess(result) -> dict:
    """Largest relative excess of the EM torque and power limits over every node and every
    grade breakpoint, for the result's speeds and mean EM forces, from the route."""
    veh, route, grid = result.vehicle, result.grid.route, result.grid
    s = result.distance_m
    v, f_m = result.speed_mps, result.optimum.f_m_n
    z = v * v
    d = 0.5 * veh.air_density_kgm3 * veh.drag_coefficient * veh.frontal_area_m2
    bps = np.array([]) if route.grade_positions_m is None else route.grade_positions_m
    worst = {"torque": -np.inf, "power": -np.inf}
    for k in range(grid.n_segments):
        s0, s1 = s[k], s[k + 1]
        inner = bps[(bps > s0) & (bps < s1)]
        pts = np.concatenate([[s0, s1], inner])
        # the segment mean: Simpson on each piece between grade breakpoints (smooth there)
        edges = np.unique(np.concatenate([[s0, s1], inner]))
        road_int = 0.0
        for a, b in zip(edges[:-1], edges[1:]):
            road_q = _road(veh, route, np.linspace(a, b, 41))
            road_int += (b - a) / 120 * (road_q[0] + road_q[-1] + 4 * road_q[1:-1:2].sum() + 2 * road_q[2:-1:2].sum())
        road_mean = road_int / (s1 - s0)
        inertia = veh.effective_mass_kg * (z[k + 1] - z[k]) / (2 * (s1 - s0))
        theta = (pts - s0) / (s1 - s0)
        z_pt = z[k] + theta * (z[k + 1] - z[k])
        f_pt = inertia + _road(veh, route, pts) + d * z_pt
        f_mean = inertia + road_mean + d * 0.5 * (z[k] + z[k + 1])
        f_em = f_m[k] + f_pt - f_mean
        torque = f_em * veh.wheel_radius_m / veh.final_gear_ratio
        worst["torque"] = max(worst["torque"], np.max(torque / veh.em_torque_max_nm - 1),
                              np.max(torque / veh.em_torque_min_nm - 1))
        power = f_em * np.sqrt(np.maximum(z_pt, 0))
        worst["power"] = max(worst["power"], np.max(power / veh.em_power_max_w - 1),
                             np.max(power / veh.em_power_min_w - 1))
    return worst


@pytest.mark.parametrize("ds", [10.0, 20.0, 50.0])
def test_grade_step_node_forces_within_limits(ds):
    result = socp.solve(route_from_mapping(GRADE_STEP), ds=ds)
    assert result.ok
    worst = independent_excess(result)
    assert worst["torque"] <= FORCE_RTOL and worst["power"] <= FORCE_RTOL, worst


def test_builtin_line_node_forces_within_limits(builtin_result):
    worst = independent_excess(builtin_result)
    assert worst["torque"] <= FORCE_RTOL and worst["power"] <= FORCE_RTOL, worst


def test_verification_reads_the_route_not_the_grid():
    """A profile checked against a grid whose copy of the route was tampered with is still
    judged by the route: a speed over the route's limit fails although the grid allows it."""
    import dataclasses

    result = socp.solve(route_from_mapping(GRADE_STEP), ds=20.0)
    grid = dataclasses.replace(result.grid, v_max_mps=result.grid.v_max_mps * 2, budget_s=result.grid.budget_s * 2)
    from socp.core.verify import verify

    ev = result.optimum
    fast = ev.v_mps / ev.v_mps.max() * 1.01 * 50 * KMH  # 1 % over the route's 50 km/h at its fastest
    failed = {c.name for c in verify(grid, result.vehicle, fast, ev.f_m_n, ev.f_g_n, ev.f_b_n, ev.battery_j[0]).failed()}
    assert "speed limit" in failed
    slow = ev.v_mps * 0.7  # later than the route's budget (not the doubled copy)
    failed = {c.name for c in verify(grid, result.vehicle, slow, ev.f_m_n, ev.f_g_n, ev.f_b_n, ev.battery_j[0]).failed()}
    assert "schedule" in failed


def graded_routes(pick):
    length = pick.floats(300, 2500)
    n_gr = pick.integers(1, 6)
    gp = np.unique(np.round(pick.floats_list(0, length, n_gr), 2))
    gv = np.array(pick.floats_list(-8, 8, gp.size))
    kmh = pick.sampled_from([30.0, 50.0, 70.0])
    return Route(stop_positions_m=np.array([0.0, length]), budget_s=np.array([1.0]),
                 speed_limit_positions_m=np.array([0.0]), speed_limit_mps=np.array([kmh * KMH]),
                 grade_positions_m=gp, grade_percent=gv, name="graded"), pick.floats(1.05, 1.6), \
        pick.sampled_from([5.0, 10.0, 20.0, 40.0])


def _grade_case(case) -> str:
    """One random graded route: its outcome; a verified optimum's node forces are within the
    limits, re-checked from the route."""
    from socp.core.reference import minimum_time_profile
    from socp.model import make_grid

    route, factor, ds = case
    _, t_min = minimum_time_profile(make_grid(route, ds), socp.Vehicle())
    if not np.all(np.isfinite(t_min)):
        return "too steep"  # a ScheduleError, covered elsewhere
    route = route.with_budgets(factor * t_min)
    try:
        result = socp.solve(route, ds=ds)
    except (ScheduleError, InfeasibleError) as exc:
        return type(exc).__name__
    if not result.ok:
        return result.status
    worst = independent_excess(result)
    assert worst["torque"] <= FORCE_RTOL and worst["power"] <= FORCE_RTOL, worst
    return "optimal"


def _random_grades(examples: int, seeded: bool = True) -> list[str]:
    """Outcomes of ``examples`` graded routes: seeded (the same whatever is installed,
    ``tests/picks.py``) or drawn by hypothesis (derandomized)."""
    if seeded:
        return [_grade_case(case) for case in seeded_cases(graded_routes, examples, SEED)]
    outcomes = []

    @settings(max_examples=examples, deadline=None, suppress_health_check=[HealthCheck.too_slow],
              derandomize=True, database=None)
    @given(strategy(graded_routes))
    def run(case):
        outcomes.append(_grade_case(case))

    run()
    return outcomes


SEED = 2026_12_18  # the default run's cases (tests/picks.py)


# The share of the climbable routes (budgets 1.05-1.6 x the minimum time) that end verified
# optimal, measured 2026-12-18: the 8 seeded examples (the same whatever is installed), 8 of
# 8; hypothesis's derandomized draws (one release's), 40 of 40 and 149 of 150 (one
# InfeasibleError); none too steep. A regression that loses one fails.
MANY_MIN_SHARE = 149 / 150


def _optimal_share(outcomes: list[str]) -> float:
    climbable = [o for o in outcomes if o != "too steep"]
    assert climbable, outcomes
    return climbable.count("optimal") / len(climbable)


def test_random_grades_node_forces_within_limits():
    outcomes = _random_grades(8)
    assert _optimal_share(outcomes) == 1.0, outcomes


@pytest.mark.slow
def test_random_grades_node_forces_within_limits_many():
    outcomes = _random_grades(150, seeded=False)
    assert _optimal_share(outcomes) >= MANY_MIN_SHARE, outcomes


@pytest.mark.parametrize("ds", [4.0, 5.0, 6.0])
def test_redrive_of_a_converged_optimum_is_never_an_error(ds):
    """The issue's route: the SCP converged, the fixed-speed re-drive stalled (a gap of < 1 J
    of fuel that Clarabel's relative tolerance cannot close): the split is kept because it
    passes the exact re-check, and the note says so."""
    result = socp.solve(socp.load_route(DATA / "redrive_min.toml"), ds=ds)
    assert result.ok
    assert result.optimum.verification.ok


@pytest.mark.parametrize("field, value, what", [
    ("dwell_s", 1e7, "dwell"), ("max_time_s", 1e9, "budget")])
def test_absurd_times_are_refused(field, value, what):
    data = {**GRADE_STEP, "stops": [{"position_m": 0.0}, {"position_m": 400.0, "max_time_s": 60.0}]}
    data["stops"][1][field] = value
    with pytest.raises(InputError, match=what):
        route_from_mapping(data)


def test_absurd_length_and_node_count_are_refused():
    long = {**GRADE_STEP, "stops": [{"position_m": 0.0}, {"position_m": 5e6, "max_time_s": 8e4}]}
    with pytest.raises(InputError, match="length"):
        route_from_mapping(long)
    from socp.model import make_grid

    with pytest.raises(InputError, match="nodes"):
        make_grid(socp.builtin_route(), 0.01)


def test_profile_csv_round_trips(tmp_path, builtin_result):
    """profile.csv holds every float exactly (shortest round-trip text), so the result can be
    re-checked from the file: positions, times and speeds read back bit for bit."""
    from socp.io.outputs import write_outputs

    write_outputs(builtin_result, tmp_path, plot=False)
    d = np.genfromtxt(tmp_path / "profile.csv", delimiter=",", names=True)
    table = builtin_result.profile_table()
    for name in ("distance_m", "time_s", "speed_kmh", "battery_energy_kwh"):
        assert np.array_equal(d[name], table[name]), name


def test_backward_simulation_reads_the_route_grade():
    """The filtered cycle's backward simulation takes the grade under the bus from the route:
    a trace that is fine on the flat misses on a climb."""
    from socp.apps.backward import backward_simulate
    from socp.model import cycle_from_arrays

    t = np.arange(0.0, 61.0)
    v_kmh = np.minimum(t * 3.0, 40.0)
    cycle = cycle_from_arrays(t, v_kmh, name="ramp")
    flat = Route(stop_positions_m=np.array([0.0, 600.0]), budget_s=np.array([60.0]),
                 speed_limit_positions_m=np.array([0.0]), speed_limit_mps=np.array([50 * KMH]))
    hill = Route(stop_positions_m=np.array([0.0, 600.0]), budget_s=np.array([60.0]),
                 speed_limit_positions_m=np.array([0.0]), speed_limit_mps=np.array([50 * KMH]),
                 grade_positions_m=np.array([0.0, 100.0]), grade_percent=np.array([0.0, 12.0]))
    veh = socp.Vehicle()
    assert backward_simulate(cycle, veh, route=flat).followable
    assert not backward_simulate(cycle, veh, route=hill).followable
