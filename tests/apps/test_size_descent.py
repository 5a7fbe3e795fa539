"""The model descent of two sizes (apps/sizing/descent.py): on costs whose optimum is known in
closed form (its stopping rules, bounds, walls and coupled sizes), and on a real line, where
no neighbouring size's exactly verified cost beats the answer by more than the tolerance."""

import math

import numpy as np
import pytest

from socp.apps.sizing.descent import P_START, descend
from socp.apps.sizing.search import FTOL, GTOL, MAX_EVALUATIONS, XTOL, Point, _Evaluations
from socp.apps.sizing.routes import InlineRoutes
from socp.apps.sizing.spec import sizing_problem
from socp.apps.sweep.worker import clear_cache

from test_size import COST, DS, SHORT

KEYS = ("battery_scale", "generator_scale")
# a route's answer where no size this small drives it (routes.solve_job): a wall
INFEASIBLE = {"route": "line", "ok": False, "status": "infeasible", "error": "InfeasibleError: too small"}


class Analytic:
    """``_Evaluations``' interface on a cost known in closed form: per size, a price ``c`` per
    scale and an energy whose sensitivity is ``-b x^-p`` (``p`` 1: ``-b log x``), plus
    ``k x0 x1`` coupling them; sizes below ``wall`` (battery) cannot be driven."""

    def __init__(self, b, p, c, k=0.0, wall=0.0):
        self.b, self.p, self.c = (np.asarray(v, float) for v in (b, p, c))
        self.k, self.wall = k, wall
        self.history: list[Point] = []

    def energy(self, x):
        e = [(-bi * math.log(xi)) if pi == 1 else bi * xi ** (1 - pi) / (pi - 1) for bi, pi, xi in zip(self.b, self.p, x)]
        return 20.0 + sum(e) + self.k * x[0] * x[1]  # 20: the energy cost's order (EUR per 100 km)

    def total(self, x):
        return self.energy(x) + float(self.c @ x)

    def gradient(self, x):
        g = -self.b * np.asarray(x) ** -self.p + self.c
        return g + self.k * np.array([x[1], x[0]])

    def __call__(self, sizes):
        x = np.array([sizes[k] for k in KEYS])
        if x[0] < self.wall:
            point = Point(dict(sizes), [INFEASIBLE], False)
        else:
            components = {name: {"per_scale_eur_per_100km": float(c)} for name, c in zip(("battery", "generator"), self.c)}
            point = Point(dict(sizes), [], True, cost={"total_cost_eur_per_100km": self.total(x)}, components=components,
                          gradient=dict(zip(KEYS, map(float, self.gradient(x)))))
        self.history.append(point)
        return point


def _run(f, start, lo, hi):
    first = f(dict(zip(KEYS, start)))
    iterations, message = descend(f, first, KEYS, lo, hi, FTOL, GTOL, XTOL, MAX_EVALUATIONS)
    best = min((q for q in f.history if q.feasible), key=lambda q: q.total)
    return best, iterations, message


def _optimum(f, lo, hi):
    """The box optimum by a fine grid refined twice (independent of the descent)."""
    a, b = np.array(lo, float), np.array(hi, float)
    for _ in range(3):
        grid = [np.linspace(a[i], b[i], 201) for i in range(2)]
        best = min(((x, y) for x in grid[0] for y in grid[1] if x >= f.wall), key=lambda xy: f.total(np.array(xy)))
        step = (b - a) / 200
        a, b = np.maximum(lo, np.array(best) - 2 * step), np.minimum(hi, np.array(best) + 2 * step)
    return np.array(best)


@pytest.mark.parametrize("p", [1.0, P_START, 2.5])
def test_interior_size_and_one_held_at_its_bound(p):
    # the battery saves energy as b x^-p (the exponent the first step guesses, and others);
    # the generator costs energy as it grows (its idle fuel): held at its lower bound
    f = Analytic(b=[2.0 if p == 1 else 3.0, -2.0], p=[p, 1.0], c=[0.6, 2.5])
    lo, hi = [0.5, 0.6], [4.0, 1.5]
    best, iterations, message = _run(f, [1.0, 1.0], lo, hi)
    x = np.array([best.sizes[k] for k in KEYS])
    exact = _optimum(f, lo, hi)
    assert x[1] == 0.6 and exact[1] == pytest.approx(0.6) and 0.5 < exact[0] < 4.0
    assert f.total(x) - f.total(exact) <= FTOL * f.total(exact)  # within the noise the rule stops at
    assert iterations >= 1 and len(f.history) <= (3 if p == P_START else 6), message
    if p == P_START:  # the model is exact: the first step lands on the optimum
        assert f.history[1].sizes["battery_scale"] == pytest.approx((3.0 / 0.6) ** (1 / p), rel=1e-12)


def test_coupled_sizes_both_inside():
    f = Analytic(b=[3.0, 4.0], p=[1.3, 2.0], c=[0.6, 1.1], k=0.15)
    lo, hi = [0.5, 0.3], [4.0, 3.0]
    best, _, message = _run(f, [1.0, 1.0], lo, hi)
    exact = _optimum(f, lo, hi)
    x = np.array([best.sizes[k] for k in KEYS])
    assert f.total(x) - f.total(exact) <= FTOL * f.total(exact), message
    assert np.all((x > np.array(lo)) & (x < np.array(hi)))
    assert len(f.history) < 20


def test_a_wall_halves_the_step_and_the_answer_is_feasible():
    # the model's first step (to 2.92) lies in the wall below 3.2: the search moves one size at
    # a time, the generator to its bound, and ends at the wall's edge, where the cost is lowest
    # among the sizes that can be driven
    f = Analytic(b=[3.0, -2.0], p=[P_START, 1.0], c=[0.6, 2.5], wall=3.2)
    lo, hi = [0.5, 0.6], [4.0, 1.5]
    best, _, message = _run(f, [4.0, 1.0], lo, hi)
    assert not f.history[1].feasible and best.feasible
    assert best.sizes["battery_scale"] >= 3.2 and best.sizes["battery_scale"] - 3.2 <= 0.05 * 3.5, message
    assert best.sizes["generator_scale"] == 0.6
    assert len(f.history) <= 15  # the wall bisected (a step back to the best, then halfway to the wall)


def test_real_line_no_neighbour_beats_the_answer():
    """On the short line, from the base sizes: the answer's exactly verified cost is not beaten
    by more than FTOL at a neighbouring battery size either side (the generator held at the
    bound the answer chose, and one step inside it)."""
    problem = sizing_problem([SHORT], {"battery_scale": [0.5, 4.0], "generator_scale": [0.3, 1.5]}, COST, ds=DS)
    evaluate = _Evaluations(problem, InlineRoutes(), 1e-3, 30, None)
    try:
        start = evaluate({"battery_scale": 1.0, "generator_scale": 1.0})
        iterations, message = descend(evaluate, start, KEYS, [0.5, 0.3], [4.0, 1.5], FTOL, GTOL, XTOL, MAX_EVALUATIONS)
        best = min((q for q in evaluate.history if q.feasible), key=lambda q: q.total)
        assert iterations >= 1 and len(evaluate.history) <= 5, message
        assert all(r["converged"] and r["verified"] for r in best.routes)
        x, y = best.sizes["battery_scale"], best.sizes["generator_scale"]
        for sizes in ({"battery_scale": x - 0.1, "generator_scale": y}, {"battery_scale": x + 0.1, "generator_scale": y},
                      {"battery_scale": x, "generator_scale": y + 0.05}):
            near = evaluate(sizes, gradient=False)
            assert near.feasible and near.total >= best.total * (1 - FTOL), sizes
    finally:
        clear_cache()
