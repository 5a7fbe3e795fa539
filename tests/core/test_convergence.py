"""The SCP converges where the paper's does (issue 25, item 1): safeguarded Anderson
acceleration of the reference (socp/core/acceleration.py) on a route whose plain SCP
contracts by only ~0.75-0.8 per iteration, with the fixed point unchanged.

Data: tests/data/fuel_cell_slow_contraction/ is the reliability issue's reproducer fuel_cell_slow_contraction
(a fuzzed fuel-cell bus: 22 kW auxiliary load, 2.6 t payload, its 85 kW fuel cell at its power
limit at almost every node; the tangent of that limit is what makes the plain SCP slow:
frozen at the fixed point, the contraction is 0.15 instead of 0.64).
"""

import numpy as np
import pytest

from conftest import DATA

import socp
from socp.core import acceleration
from socp.core.acceleration import ReferenceAccelerator
from socp.core.scp import ScpSolver
from socp.model import load_route, load_vehicle, make_grid

SLOW = DATA / "fuel_cell_slow_contraction"


def _slow_solver(ds):
    route, vehicle = load_route(SLOW / "route.toml"), load_vehicle(SLOW / "vehicle.toml")
    return ScpSolver(make_grid(route, ds), vehicle)


def test_the_slow_fuel_cell_route_converges_well_under_20_iterations():
    # before: "not converged" after 20 iterations, delta 4.3e-3 m/s at the 20th (ds 20 m)
    plain = _slow_solver(20.0).run(accelerate=False)
    assert not plain.converged and plain.history[-1].delta_mps > 2e-3
    res = _slow_solver(20.0).run()
    assert res.ok, res.status
    assert res.iterations <= 15
    assert any(it.step == "accelerated" for it in res.history)
    assert res.history[-1].tolerance == "final" and res.history[-1].delta_mps <= res.eps_mps


@pytest.mark.slow
def test_the_reproducer_at_ds5_converges_in_at_most_14_iterations():
    # the reproducer as filed: ds 5 m, plain 1.5e-3 m/s after 20 iterations
    res = _slow_solver(5.0).run()
    assert res.ok and res.iterations <= 14


@pytest.mark.slow
def test_the_accelerated_scp_stops_at_the_plain_scps_fixed_point():
    # acceleration changes where the problem is linearised, not what the loop converges to:
    # run both far below the default eps, their speeds agree to that eps' order
    tight = dict(eps_mps=1e-6, max_iterations=120)
    plain = _slow_solver(20.0).run(accelerate=False, **tight)
    fast = _slow_solver(20.0).run(**tight)
    assert plain.converged and fast.converged
    assert fast.iterations < plain.iterations / 2
    w = plain.grid.node_weights_m / plain.grid.length_m
    assert np.sum(np.abs(plain.speed_mps - fast.speed_mps) * w) < 1e-5
    assert abs(plain.summary()["fuel_mj"] - fast.summary()["fuel_mj"]) < 1e-7 * plain.summary()["fuel_mj"]


def test_golden_routes_take_only_plain_steps(builtin_result):
    # a fast contraction (0.2 per iteration here) is left exactly as it was: every golden
    # figure (tests/golden.py) is the plain iteration's, bit for bit
    assert builtin_result.ok and all(it.step == "plain" for it in builtin_result.history)


# -- the accelerator itself, on a linear map with a spread spectrum like the route's
def _linear_map(n=40, top=0.8, seed=0):
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    J = q @ np.diag(np.linspace(0.0, top, n)) @ q.T
    x_star = 5.0 + rng.random(n)
    return (lambda x: x_star + J @ (x - x_star)), x_star


def _delta(a, b):
    return float(np.mean(np.abs(a - b)))


def _iterate(T, x, acc=None, eps=1e-6, limit=200):
    for it in range(1, limit + 1):
        g = T(x)
        d = _delta(g, x)
        if d <= eps:
            return it, g
        x = g if acc is None else acc.next_reference(x, g, d)
    return limit, g


def test_anderson_beats_the_plain_iteration_on_a_slow_linear_map():
    T, x_star = _linear_map()
    x0 = x_star + 0.05
    plain, _ = _iterate(T, x0)
    fast, x = _iterate(T, x0, ReferenceAccelerator(np.ones(x0.size)))
    assert fast < plain / 2
    assert np.max(np.abs(x - x_star)) < 1e-5


def test_a_fast_contraction_is_never_extrapolated():
    T, x_star = _linear_map(top=0.3)
    acc = ReferenceAccelerator(np.ones(40))
    x = x_star + 0.05
    for _ in range(8):
        g = T(x)
        nxt = acc.next_reference(x, g, _delta(g, x))
        assert nxt is g or np.array_equal(nxt, g)  # the plain step, bit for bit
        x = nxt
    assert acc.steps == 0


def _first_extrapolation():
    """An accelerator on the linear map, stepped until it first extrapolates: (it, the reference)."""
    T, x_star = _linear_map()
    acc = ReferenceAccelerator(np.ones(40))
    x = x_star + 0.05
    while not acc.accelerated:
        g = T(x)
        x = acc.next_reference(x, g, _delta(g, x))
    return acc, x


def test_a_worse_extrapolation_is_rejected_for_the_plain_step_of_its_base():
    acc, x = _first_extrapolation()
    base = acc.plain.copy()
    # pretend the extrapolated reference did badly: its delta is that of its base
    g_bad = x + 10.0
    again = acc.next_reference(x, g_bad, 10.0)
    assert acc.rejected == 1 and not acc.accelerated
    assert np.array_equal(again, base)


def test_a_failed_extrapolation_falls_back_to_the_plain_step():
    acc, x = _first_extrapolation()
    base = acc.plain.copy()
    assert np.array_equal(acc.fall_back(), base)
    assert acc.failed == 1 and not acc.accelerated


def test_extrapolated_speeds_stay_at_or_above_zero():
    # a map whose fixed point is at rest at some nodes (stops): the proposal is clipped at 0
    T, x_star = _linear_map()
    x_star[:5] = 0.0
    T0 = lambda x: np.where(np.arange(x.size) < 5, 0.0, T(x))  # noqa: E731
    acc = ReferenceAccelerator(np.ones(40))
    x = np.abs(x_star + 0.05)
    for _ in range(30):
        g = T0(x)
        x = acc.next_reference(x, g, _delta(g, x))
        assert np.all(x >= 0.0) and np.all(x[:5] == 0.0)
    assert acc.steps > 0


def test_the_accelerator_starts_only_below_its_delta():
    assert acceleration.START_DELTA <= 0.5  # the linear regime, not the first steering steps
    T, x_star = _linear_map()
    acc = ReferenceAccelerator(np.ones(40))
    x = x_star + 5.0  # delta 5 m/s: far
    g = T(x)
    assert np.array_equal(acc.next_reference(x, g, _delta(g, x)), g)
    g2 = T(g)
    assert np.array_equal(acc.next_reference(g, g2, _delta(g2, g)), g2) and acc.steps == 0


def test_an_extrapolation_whose_problem_fails_is_solved_again_at_the_plain_step(monkeypatch):
    # an extrapolated reference so low (0.3 m/s everywhere, floored at 1 m/s) that its
    # tangent limits cut off every speed the budgets need: the loop must not fail on it
    calls, extrapolate = [], ReferenceAccelerator._extrapolate

    def crawl(self):
        calls.append(1)
        return np.full(self._x[-1].size, 0.3) * (self._g[-1] > 0) if len(calls) == 1 else extrapolate(self)

    monkeypatch.setattr(ReferenceAccelerator, "_extrapolate", crawl)
    res = _slow_solver(20.0).run()
    steps = [it.step for it in res.history]
    assert steps.count("plain, extrapolation failed") == 1 and "accelerated" in steps
    assert res.ok and res.iterations <= 16
