"""Battery and charger sized together on a day (issue 27, item 1): the charger power chosen
inside the day's convex problem at its price, the battery by cutting planes. Checked against
days solved at fixed charger powers (``socp day``'s own solve, no sizing code): the chosen
charger is no dearer than its neighbours, and the pair no dearer than a grid over both."""

from types import SimpleNamespace

import numpy as np
import pytest
from conftest import day_toml, rel

from socp.apps.day import solve_day
from socp.apps.sizing import size, sizing_problem
from socp.apps.sizing.costs import component_costs, energy_cost_eur
from socp.apps.sizing.search import FTOL_1D
from socp.model import InputError
from socp.model.day import load_day

BOUNDS = {"battery_scale": [0.8, 2.0], "charger_kw": [5.0, 60.0]}
# route answers (routes.solve_job): no size this small drives it (a wall); a solve refused by
# the exact re-check (no wall)
INFEASIBLE = {"route": "day", "ok": False, "status": "infeasible", "error": "InfeasibleError: battery too small"}
REFUSED = {"route": "day", "ok": False, "status": "not verified", "error": "result not verified"}
COST = {"battery_eur_per_kwh": 400.0, "charger_eur_per_kw": 500.0, "electricity_eur_per_kwh": 0.25,
        "service_years": 8, "interest_rate": 0.05, "annual_km": 70000}


@pytest.fixture(scope="module")
def day_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("size_day") / "day.toml"
    path.write_text(day_toml(3, 60.0, "sizing day"))
    return path


@pytest.fixture(scope="module")
def sized(day_file):
    return size(None, BOUNDS, COST, days=[str(day_file)], workers=0)


def _fixed_cost(problem, day, scale: float, charger_kw: float) -> float | None:
    """Total cost per 100 km of the day driven at a fixed battery scale and charger power
    (every charger at it), from ``solve_day``: None where it cannot be driven."""
    vehicle = problem.vehicle.resized(battery_scale=scale)
    try:
        out = solve_day(day, vehicle, problem.ds, charger_kw=charger_kw)
    except Exception:  # noqa: BLE001 - an infeasible day has no cost
        return None
    if not out.ok:
        return None
    figures = out.result.summary(reference=False, sensitivities=False)
    energy = energy_cost_eur(figures, vehicle, problem.prices) * 1e5 / figures["distance_m"]
    parts = component_costs(problem.vehicle, problem.prices, {"battery_scale": scale, "charger_kw": charger_kw})
    return energy + sum(c["cost_eur_per_100km"] for c in parts.values())


def test_the_pair_is_no_dearer_than_its_neighbours_or_a_grid_of_fixed_days(sized, day_file):
    assert sized.ok and sized.method == "cutting planes"
    x, p = sized.sizes["battery_scale"], sized.sizes["charger_kw"]
    lo, hi = BOUNDS["charger_kw"]
    assert lo - 1e-6 <= p <= hi + 1e-6
    problem = sized.problem
    day = load_day(day_file)
    here = _fixed_cost(problem, day, x, p * (1 + 1e-4))  # a hair above the power: the fixed day keeps its interior
    assert here is not None and rel(here, sized.best.total) < 1e-3
    # the charger chosen inside the solve is the cheapest for this battery: its neighbours cost more
    for q in (max(lo, 0.8 * p), min(hi, 1.25 * p)):
        if abs(q - p) > 1e-3 * p:
            other = _fixed_cost(problem, day, x, q)
            assert other is None or other >= sized.best.total * (1 - 1e-4), (q, other, sized.best.total)
    grid = [_fixed_cost(problem, day, a, b) for a in np.linspace(*BOUNDS["battery_scale"], 3)
            for b in np.linspace(*BOUNDS["charger_kw"], 3)]
    feasible = [c for c in grid if c is not None]
    assert feasible, "no grid case drives the day"
    assert sized.best.total <= min(feasible) * (1 + FTOL_1D)  # the search's own stopping tolerance
    # the charger here is the smallest this battery allows (its floor binds: no interior below,
    # sensitivity.PINNED): no marginal per kW of it, where a figure would be one side's at most
    assert set(sized.marginal()) == {"battery_per_kwh"}
    assert "per_common_charger_kw" not in sized.best.routes[0]["sensitivities"]


def test_the_figure_shows_the_battery_against_the_charger(sized):
    from socp.io.size_plots import size_cost_figure

    fig = size_cost_figure(sized)
    titles = [ax.get_title() for ax in fig.axes]
    assert "battery against charger" in titles
    trade = fig.axes[titles.index("battery against charger")]
    stars = [line for line in trade.lines if line.get_label() == "optimum"]
    assert stars and np.allclose(stars[0].get_xydata()[0], [sized.sizes["battery_scale"], sized.sizes["charger_kw"]])


def test_charger_kw_needs_one_day_with_chargers(day_file):
    with pytest.raises(InputError, match="charger_kw: sizes the common power of one day's chargers"):
        sizing_problem(["example_line"], BOUNDS, COST, days=[str(day_file)])
    with pytest.raises(InputError, match="charger_eur_per_kw"):
        sizing_problem(None, BOUNDS, {k: v for k, v in COST.items() if k != "charger_eur_per_kw"},
                       days=[str(day_file)])


def test_two_workers_start_from_the_base_and_a_size_beside_it(sized, day_file):
    # one batch of two: the base (clipped) and KINK_PROBE of the bounds above it (for the
    # power's curvature, not the largest); on this day neither drives it (the 60 kW chargers
    # are too weak for a pack at 1), so the largest comes next, as from one size at a time;
    # the same optimum, to the last bit: the cost falls to the largest
    from socp.apps.sizing.search import KINK_PROBE

    both = size(None, BOUNDS, COST, days=[str(day_file)], workers=2)
    lo, hi = BOUNDS["battery_scale"]
    assert [p.sizes["battery_scale"] for p in both.history] == [1.0, pytest.approx(1.0 + KINK_PROBE * (hi - lo)), hi]
    assert [p.feasible for p in both.history] == [False, False, True]
    assert [p.feasible for p in sized.history] == [False, True]
    assert both.ok and rel(both.best.total, sized.best.total) < 1e-6
    assert both.sizes["battery_scale"] == sized.sizes["battery_scale"] == hi


class _Cost:
    """A stand-in for the evaluations: a convex cost of one size with a kink (as a charger
    reaching its bound makes it) and a wall below which no size drives the route."""

    def __init__(self, f, df, wall=-np.inf, slots=1):
        from socp.apps.sizing.search import Point

        self.Point, self.f, self.df, self.wall, self.history = Point, f, df, wall, []
        self.runner, self.rounds, self.per_round = SimpleNamespace(slots=slots), 0, []

    def batch(self, many, gradient=True, keep=True):
        self.rounds += 1
        self.per_round.append(len(many))
        return [self(sizes, gradient, keep) for sizes in many]

    def __call__(self, sizes, gradient=True, keep=True):
        x = sizes["battery_scale"]
        ok = x > self.wall
        p = self.Point(dict(sizes), [] if ok else [INFEASIBLE], ok, cost={"total_cost_eur_per_100km": self.f(x)} if ok else None,
                       gradient={"battery_scale": self.df(x)} if ok else None)
        self.history.append(p)
        return p


@pytest.mark.parametrize("slots", [1, 2])
@pytest.mark.parametrize("wall, x0", [(-np.inf, 1.0), (0.9, 1.0), (1.2, 2.0)])
def test_cutting_planes_find_a_kink_in_few_evaluations_and_step_off_a_wall(wall, x0, slots):
    from socp.apps.sizing.search import _cutting_planes

    kink = 1.37  # left: a curved fall; right: a steep linear rise
    f = lambda x: 30 + (x - 1.6) ** 2 * 4 if x < kink else 30 + (kink - 1.6) ** 2 * 4 + 20 * (x - kink)  # noqa: E731
    df = lambda x: 8 * (x - 1.6) if x < kink else 20.0  # noqa: E731
    cost = _Cost(f, df, wall, slots)
    problem = SimpleNamespace(sized=["battery_scale"], bounds={"battery_scale": (0.5, 3.0)}, routes=["r"])
    start = cost({"battery_scale": x0})  # from 2.0 the tangents first point below the wall at 1.2
    if wall == 0.9:
        cost({"battery_scale": 0.6})  # a size below the wall, seen before the search
    _, message = _cutting_planes(problem, cost, start)
    best = min((p for p in cost.history if p.feasible), key=lambda p: p.total)
    assert best.total <= f(kink) * (1 + FTOL_1D) and "LOWER BOUND" in message
    assert len(cost.history) <= 8  # L-BFGS-B's line search took 19 on the example day's kink
    rounds[slots].append(cost.rounds)  # two sizes a round (two workers): fewer rounds, compared below


rounds = {1: [], 2: []}


def test_two_sizes_a_round_take_no_more_rounds():
    # after the parametrised kinks above (pytest runs a module's tests in order)
    assert len(rounds[1]) == len(rounds[2]) == 3
    assert sum(rounds[2]) <= sum(rounds[1]), rounds  # never more (examples/size_day.toml: fewer, README)


KINK = 0.83  # where the charger of _ChargerCost reaches its lower bound


class _ChargerCost(_Cost):
    """``_Cost`` of a day with a sized charger: the smallest power the battery allows,
    ``power(x)`` (convex, falling), held at ``[lo, hi]`` (above ``hi`` no size drives the day),
    priced in the cost; each point carries the power and, where asked, its slope."""

    def __init__(self, slots, with_slope=True, lo=20.0, hi=200.0):
        power = lambda x: 20.0 + 250.0 * (KINK - x) + 100.0 * (KINK - x) ** 2  # noqa: E731 - 20 kW at KINK
        dpower = lambda x: -250.0 - 200.0 * (KINK - x)  # noqa: E731
        self.p, self.dp, self.lo, self.hi, self.with_slope = power, dpower, lo, hi, with_slope
        held = lambda x: min(max(power(x), lo), hi)  # noqa: E731
        f = lambda x: 10.0 * x + 0.05 * held(x) + 30.0  # noqa: E731
        df = lambda x: 10.0 + (0.05 * dpower(x) if lo < power(x) < hi else 0.0)  # noqa: E731
        wall = KINK - (-250.0 + np.sqrt(250.0 ** 2 + 400.0 * (hi - 20.0))) / 200.0  # where 200 kW no longer does
        super().__init__(f, df, wall, slots)

    def __call__(self, sizes, gradient=True, keep=True):
        p = super().__call__(sizes, gradient, keep)
        x = sizes["battery_scale"]
        if p.feasible:
            inside = self.lo < self.p(x) < self.hi
            p.sizes["charger_kw"] = min(max(self.p(x), self.lo), self.hi)
            slope = (self.dp(x) if inside else 0.0) if self.with_slope else None
            p.routes = [{"sensitivities": {} if slope is None else {"charger_kw_per_battery_scale": slope}}]
        return p


@pytest.mark.parametrize("x0", [0.6, 1.2])
def test_a_charger_reaching_its_bound_is_found_by_newton_steps_on_its_power(x0):
    # the kink where the charger reaches its lower bound (KINK), from either side: the
    # power's slope per unit of battery puts a size just short of it, the last round one
    # size (a pair's second only where the Newton step is long), in no more rounds than the
    # tangents alone take, with fewer sizes
    from socp.apps.sizing.search import _cutting_planes

    bounds = {"battery_scale": (0.5, 1.3), "charger_kw": (20.0, 200.0)}
    problem = SimpleNamespace(sized=["battery_scale"], bounds=bounds, routes=["day"])
    kink = KINK
    runs = {}
    for with_slope in (True, False):
        cost = _ChargerCost(2, with_slope)
        first = cost.batch([{"battery_scale": x0}, {"battery_scale": 1.3}])  # as _start: base and largest
        _, message = _cutting_planes(problem, cost, next(q for q in first if q.feasible))
        best = min((q for q in cost.history if q.feasible), key=lambda q: q.total)
        assert best.total <= cost.f(kink) * (1 + FTOL_1D) and "LOWER BOUND" in message
        runs[with_slope] = cost
    newton, tangents = runs[True], runs[False]
    assert newton.rounds <= tangents.rounds, (newton.rounds, tangents.rounds)
    assert len(newton.history) < len(tangents.history)
    assert newton.per_round[-1] == 1 and tangents.per_round[-1] == 2, (newton.per_round, tangents.per_round)
    last = newton.history[-1].sizes["battery_scale"]
    assert last < kink and kink - last < 2e-3 * 0.8  # just short of the kink, on the interior side


def test_two_sizes_inside_the_chargers_bounds_bracket_its_kink_in_one_round():
    # the start's pair where a day's charger is sized: the base and a size beside it, both
    # with the power inside its bounds (_kink_probe): the next round is a Newton step (short
    # of the kink: the power is convex) and the cubic through both powers and slopes pushed
    # past it; the search ends there, in fewer rounds than from the base and the largest
    from socp.apps.sizing.search import KINK_PROBE, _cutting_planes

    bounds = {"battery_scale": (0.5, 1.3), "charger_kw": (20.0, 200.0)}
    problem = SimpleNamespace(sized=["battery_scale"], bounds=bounds, routes=["day"])
    runs = {}
    for second in (0.6 + KINK_PROBE * 0.8, 1.3):
        cost = _ChargerCost(2)
        first = cost.batch([{"battery_scale": 0.6}, {"battery_scale": second}])
        _, message = _cutting_planes(problem, cost, first[0])
        best = min((q for q in cost.history if q.feasible), key=lambda q: q.total)
        assert best.total <= cost.f(KINK) * (1 + FTOL_1D) and "LOWER BOUND" in message
        runs[second] = cost
    probe, largest = runs.values()
    assert probe.rounds == 2 and probe.rounds < largest.rounds, (probe.per_round, largest.per_round)
    short, past = sorted(q.sizes["battery_scale"] for q in probe.history[2:])
    assert short < KINK < past  # one on each side of the kink


class _FailsInBand:
    """Mixed into a stand-in cost: its solves fail inside ``band``, refused (no wall: sizes
    above and below drive)."""

    band = (0.0, 0.0)

    def __call__(self, sizes, gradient=True, keep=True):
        if self.band[0] < sizes["battery_scale"] < self.band[1]:
            point = self.Point(dict(sizes), [REFUSED], False)
            self.history.append(point)
            return point
        return super().__call__(sizes, gradient, keep)


class _RefusedBand(_FailsInBand, _ChargerCost):
    """``_ChargerCost`` whose solves fail just short of its kink."""

    band = (KINK - 0.03, KINK - 1e-4)


def test_a_size_that_fails_where_newton_points_is_never_evaluated_again():
    # a failure that is no wall (a solve refused, as by its exact re-check) just short of the
    # kink, where the Newton step lands: the search moves above it, never asks the same size
    # twice, and ends
    from socp.apps.sizing.search import XTOL, _cutting_planes

    bounds = {"battery_scale": (0.5, 1.3), "charger_kw": (20.0, 200.0)}
    problem = SimpleNamespace(sized=["battery_scale"], bounds=bounds, routes=["day"])
    cost = _RefusedBand(2)
    first = cost.batch([{"battery_scale": 0.6}, {"battery_scale": 1.3}])
    _, message = _cutting_planes(problem, cost, first[0])
    xs = sorted(q.sizes["battery_scale"] for q in cost.history)
    assert all(b - a >= XTOL * 0.8 for a, b in zip(xs, xs[1:])), xs
    assert len(cost.history) < 20, (len(cost.history), message)
    best = min((q for q in cost.history if q.feasible), key=lambda q: q.total)
    assert best.total < cost.f(0.6)


def test_newton_steps_on_the_power_head_for_the_smallest_feasible_battery():
    # the cost falls towards small batteries (the charger is cheap): the optimum is the
    # smallest battery 200 kW still carries through the day, a wall below it; found to the
    # search's step tolerance, in no more rounds than the tangents and halving alone take
    from socp.apps.sizing.search import XTOL, _cutting_planes

    bounds = {"battery_scale": (0.2, 1.3), "charger_kw": (20.0, 200.0)}
    problem = SimpleNamespace(sized=["battery_scale"], bounds=bounds, routes=["day"])
    rounds = {}
    for with_slope in (True, False):
        cost = _ChargerCost(2, with_slope)
        cost.f = lambda x, c=cost: 40.0 * x + 0.001 * min(max(c.p(x), 20.0), 200.0)
        cost.df = lambda x, c=cost: 40.0 + (0.001 * c.dp(x) if 20.0 < c.p(x) < 200.0 else 0.0)
        first = cost.batch([{"battery_scale": 0.8}, {"battery_scale": 1.3}])
        _cutting_planes(problem, cost, first[0])
        best = min((q for q in cost.history if q.feasible), key=lambda q: q.total)
        assert 0.0 < best.sizes["battery_scale"] - cost.wall <= 2 * XTOL * 1.1, (best.sizes, cost.wall)
        rounds[with_slope] = cost.rounds
    assert rounds[True] <= rounds[False], rounds


class _Recording:
    """Runs the jobs in this process and keeps them (what each evaluation was sent)."""

    slots = 1

    def __init__(self):
        self.jobs = []

    def map(self, jobs):
        from socp.apps.sizing.routes import solve_job

        self.jobs += jobs
        return [solve_job(job) for job in jobs]


def test_a_day_starts_from_its_trips_alone_and_reaches_the_optimum_a_neighbours_start_reaches(day_file):
    """Each evaluation of a day starts from its trips driven alone at its own size, not from
    another size's optimum (sent no start: the worker solves the trips); a start from the
    other size's optimum reaches the same fixed point to the SCP's tolerance."""
    from socp.apps.sizing.routes import RouteJob, solve_job
    from socp.apps.sizing.search import _Evaluations
    from socp.core.scp import DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS

    problem = sizing_problem(None, {"battery_scale": [2.0, 2.6], "charger_kw": [5.0, 60.0]}, COST, days=[str(day_file)])
    runner = _Recording()
    evaluate = _Evaluations(problem, runner, DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS, None)
    other = evaluate({"battery_scale": 2.5})
    here = evaluate({"battery_scale": 2.0})
    assert other.feasible and here.feasible
    assert [job.v_start for job in runner.jobs] == [None, None]
    vehicle = problem.vehicle.resized(battery_scale=2.0)
    warm = solve_job(RouteJob(0, problem.routes[0], problem.ds, vehicle, other.speeds[0], False, DEFAULT_EPS_MPS,
                              DEFAULT_MAX_ITERATIONS))
    assert warm["ok"]
    for key in ("grid_energy_kwh", "battery_energy_used_kwh", "charger_power_kw"):
        assert rel(warm["figures"][key], here.routes[0]["figures"][key]) < 1e-4, key
    # the two optima's speeds: their mean gap (eq. (25)'s measure on a grid of equal steps)
    # within the SCP's tolerance
    gap = float(np.mean(np.abs(warm["v_mps"] - here.speeds[0])))
    assert gap <= 2 * DEFAULT_EPS_MPS, gap


class _Holed(_FailsInBand, _Cost):
    """A smooth convex cost whose solves fail, no wall, inside ``band`` (above the optimum)."""

    def __init__(self, band, slots):
        super().__init__(lambda x: 30 + 4 * (x - 0.7) ** 2, lambda x: 8 * (x - 0.7), slots=slots)
        self.band = band


@pytest.mark.parametrize("slots", [1, 2])
def test_a_failed_solve_above_the_optimum_is_no_wall(slots):
    # the tangents at 0.5 and 1.3 first point at 0.9, where the solve fails (not as
    # infeasible): taken for a wall, it would have held the search above 0.9 (the best cost
    # 30.16, at 0.5); a hole, the search goes round it to the optimum at 0.7
    from socp.apps.sizing.search import XTOL, _cutting_planes

    problem = SimpleNamespace(sized=["battery_scale"], bounds={"battery_scale": (0.5, 1.3)}, routes=["day"])
    cost = _Holed((0.85, 0.95), slots)
    first = cost.batch([{"battery_scale": 0.5}, {"battery_scale": 1.3}])
    _cutting_planes(problem, cost, first[0])
    failed = [q for q in cost.history if not q.feasible]
    assert failed and not any(q.infeasible for q in failed)
    assert all(0.85 < q.sizes["battery_scale"] < 0.95 for q in failed)
    best = min((q for q in cost.history if q.feasible), key=lambda q: q.total)
    # within the cutting planes' tolerance of the optimum (the wall would leave 0.16 above it)
    assert best.sizes["battery_scale"] < 0.85 and best.total - 30.0 <= FTOL_1D * 30.0, best.sizes
    xs = sorted(q.sizes["battery_scale"] for q in cost.history)
    assert all(b - a >= XTOL * 0.8 * 0.8 for a, b in zip(xs, xs[1:])), xs
