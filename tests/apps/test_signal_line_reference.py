"""A route with signals (examples/signal_line.toml): the reference column is a profile the
bus can drive within the speed limits on the timetable, and the time line counts the work
of every solve made to choose the windows, not that of the one kept (issue 21, item 10)."""

from pathlib import Path

import numpy as np
import pytest

import socp
from socp.core.api import _solve_route
from socp.core.reference import retimed_speeds, timed_profile
from socp.apps.signals.search import WORK_TIMES, solve_with_signals
from socp.model import make_grid

LINE = Path(__file__).resolve().parents[2] / "examples" / "signal_line.toml"


@pytest.fixture(scope="module")
def line_result():
    return socp.solve(socp.load_route(LINE), socp.Vehicle(), ds=10.0)


def test_the_reference_is_drivable_within_the_limits(line_result):
    """It was the optimum without signals scaled by 1.14 after signal 1: 57 km/h under 50."""
    g, v = line_result.grid, line_result.reference_v_mps
    assert np.all(v <= g.v_max_mps * (1 + 1e-12))
    ref = line_result.reference
    assert ref.drivable and ref.verified, ref.reason or ref.verification.describe()
    summary = line_result.summary()
    assert summary["reference"]["max_speed_kmh"] <= 50.0 + 1e-9
    assert summary["reference"]["fuel_mj"] > summary["fuel_mj"]  # the optimum is the better of the two


def test_the_time_figures_sum_every_solve():
    route, vehicle = socp.load_route(LINE), socp.Vehicle()
    solved = []

    def solve(r, v_ref):
        result = _solve_route(r, vehicle, 10.0, v_ref=v_ref, eps_mps=1e-3, max_iterations=20, continuation=True,
                              progress=None)
        solved.append(result)
        return result

    best = solve_with_signals(route, vehicle, 10.0, solve)
    assert len(solved) >= 2  # the route without its signals, then the trials
    summary = best.summary()
    for key in WORK_TIMES:
        each = [r.summary(reference=False, sensitivities=False)[key] for r in solved]
        assert summary[key] == pytest.approx(sum(each), rel=1e-12), key
    assert summary["clarabel_time_s"] > max(r.summary(reference=False)["clarabel_time_s"] for r in solved)
    assert summary["assembly_time_s"] + summary["clarabel_time_s"] + summary["update_time_s"] <= summary["solve_time_s"]


def test_retimed_pieces_keep_the_limit_and_the_time():
    rng = np.random.default_rng(21)
    for _ in range(200):
        n = int(rng.integers(3, 40))
        ds = rng.uniform(2.0, 15.0, n - 1)
        v_max = rng.uniform(5.0, 20.0, n)
        v = np.minimum(v_max, rng.uniform(0.1, 20.0, n))
        v[0] = 0.0 if rng.random() < 0.5 else v[0]
        fastest = np.concatenate([[v[0]], v_max[1:-1], [v[-1]]])
        t_min = float(np.sum(2 * ds / (fastest[:-1] + fastest[1:])))
        want = t_min * rng.uniform(0.8, 3.0)
        standing = np.concatenate([[v[0]], np.zeros(n - 2), [v[-1]]])  # its ends kept, it is no slower than this
        with np.errstate(divide="ignore"):
            t_max = float(np.sum(2 * ds / (standing[:-1] + standing[1:])))
        inner = retimed_speeds(v, v_max, ds, want)
        assert np.all(inner <= v_max[1:-1])
        u = np.concatenate([[v[0]], inner, [v[-1]]])
        took = float(np.sum(2 * ds / (u[:-1] + u[1:])))
        assert took == pytest.approx(min(max(want, t_min), t_max), rel=1e-5)


def test_a_timed_profile_is_drivable_and_on_time(line_result):
    """Two pieces of one interval scaled the opposite ways: a jump where they meet that the
    bus cannot drive, until made drivable and aimed again."""
    from socp.core.evaluate import evaluate_profile

    grid = make_grid(line_result.grid.route, 10.0)
    v = line_result.speed_mps.copy()
    k = int(np.searchsorted(grid.positions_m, 450.0))
    cum = np.concatenate([[0.0], np.cumsum(2 * grid.ds_m / (v[:-1] + v[1:]))])
    first, last = grid.stop_nodes[0], grid.stop_nodes[1]
    pieces = [(first, k, (cum[k] - cum[first]) * 1.15), (k, last, (cum[last] - cum[k]) * 1.02)]
    u = timed_profile(grid, line_result.vehicle, v, pieces)
    assert np.all(u <= grid.v_max_mps * (1 + 1e-12))
    ev = evaluate_profile(grid, line_result.vehicle, u)
    assert ev.drivable, ev.reason
    cu = np.concatenate([[0.0], np.cumsum(2 * grid.ds_m / (u[:-1] + u[1:]))])
    for k0, k1, want in pieces:
        assert cu[k1] - cu[k0] == pytest.approx(want, abs=1e-2)
