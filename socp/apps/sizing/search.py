"""The search: cutting planes for one size, else the model descent (``descent.py``) over the
sizes, each evaluation every route solved once (the
package's docstring says how)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...core.api import DEFAULT_DS_M
from ...core.scp import DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS
from ...errors import InfeasibleError
from .costs import COMPONENTS, component_costs, energy_cost_eur, eur_per_objective_unit
from .descent import METHOD, descend
from .routes import RouteJob, route_runner
from .spec import SizingProblem, sizing_problem

# the descent (descent.py): stop when a step's predicted gain is below FTOL of the cost
# (the SCP tolerance leaves about 1e-5 of noise in the energy), when the projected gradient
# is below GTOL per unit of the normalised sizes, or when a step would move every size by
# less than XTOL of its bounds from the best size yet: the sensitivities' few per cent of
# error would otherwise keep it shrinking its step, one full evaluation per trial, for
# gains far below the noise.
FTOL, GTOL, XTOL = 1e-5, 1e-4, 1e-3
# one size (_cutting_planes): stop when the best cost is within this share of the tangents'
# lower bound; the sensitivities' few per cent of error make a tighter bound cost solves
# for gains below them
FTOL_1D = 1e-3
# a route's answer status that makes a size a wall (routes.solve_job)
WALL_STATUSES = ("infeasible", "invalid")
MAX_EVALUATIONS = 60
PROFILE_POINTS = 5  # per size in the figure, across its bounds (the optimum added)


@dataclass
class Point:
    """One evaluation: every route solved at ``sizes``."""

    sizes: dict[str, float]
    routes: list[dict]  # each route's answer (routes.solve_job), speed left out
    feasible: bool  # every route converged and verified
    cost: dict | None = None  # total_cost_eur_per_100km, energy_cost_eur_per_100km, <component>_cost_eur_per_100km
    components: dict | None = None
    gradient: dict | None = None  # d total / d scale, EUR/100 km per unit of each size
    speeds: list = field(default_factory=list, repr=False)  # each route's optimum speed (warm starts)

    @property
    def total(self) -> float:
        return self.cost["total_cost_eur_per_100km"] if self.feasible else float("inf")

    @property
    def infeasible(self) -> bool:
        """A route cannot be driven at these sizes (its problem infeasible, or the vehicle
        invalid): a wall, below which a smaller component is no more feasible. A solve that
        failed otherwise (not converged, refused by the exact re-check, a solver error) says
        nothing about other sizes."""
        return not self.feasible and any(r.get("status") in WALL_STATUSES for r in self.routes if not r["ok"])

    def record(self) -> dict:
        out = {"sizes": self.sizes, "feasible": self.feasible}
        if self.feasible:
            out["total_cost_eur_per_100km"] = self.total
            if self.gradient is not None:
                out["gradient_eur_per_100km"] = self.gradient
        else:
            out["errors"] = {r["route"]: r["error"] for r in self.routes if not r["ok"]}
        return out


@dataclass
class SizeResult:
    """The chosen sizes, their cost, each route's solve there, and how they were found."""

    problem: SizingProblem = field(repr=False)
    best: Point
    history: list[Point] = field(repr=False)
    iterations: int  # of the optimiser
    message: str  # the optimiser's reason to stop
    solves: int  # route solves of the optimisation
    scp_iterations: int  # of those solves
    wall_time_s: float  # the optimisation (the figure's solves not included)
    profiles: dict[str, list[dict]] = field(default_factory=dict)  # size -> [{value, total, feasible}]
    profile_time_s: float = 0.0
    profile_solves: int = 0
    method: str = METHOD  # or "cutting planes" (one size), "none" (charger_kw alone)

    @property
    def sizes(self) -> dict[str, float]:
        return self.best.sizes

    @property
    def ok(self) -> bool:
        return self.best.feasible

    def marginal(self) -> dict | None:
        """The total cost per unit of each component the optimiser moves, at the optimum (the
        gradient per scale over the component's size at scale 1: EUR/100 km per kWh of
        battery, per kW of generator; per kW of a day's sized charger, its power held where
        the day's solve chose it); near 0 at an optimum inside the bounds."""
        if self.best.gradient is None:
            return None
        out = {}
        base = self.problem.vehicle.file_keys()
        for key, g in self.best.gradient.items():
            component, _, size_key, unit = COMPONENTS[key]
            out[f"{component}_per_{unit}"] = g / (1.0 if size_key is None else base[size_key])
        return out

    def to_dict(self) -> dict:
        routes = []
        for r, w in zip(self.best.routes, self.problem.weights):
            row = {"route": r["route"], "weight": w, "status": r["status"], "converged": r.get("converged", False),
                   "verified": r.get("verified", False), "iterations": r["iterations"],
                   "energy_cost_eur_per_100km": r.get("energy_cost_eur_per_100km")}
            row.update(r.get("figures", {}))
            routes.append(row)
        return {
            "sizes": self.sizes, "bounds": {k: list(v) for k, v in self.problem.bounds.items()},
            "vehicle_powertrain": self.problem.vehicle.powertrain,
            "cost": self.best.cost, "components": self.best.components, "gradient_eur_per_100km": self.best.gradient,
            "marginal_eur_per_100km": self.marginal(),
            "routes": routes, "ok": self.ok,
            "method": self.method, "iterations": self.iterations, "evaluations": len(self.history),
            "solves": self.solves,
            "scp_iterations": self.scp_iterations, "optimiser_message": self.message,
            "wall_time_s": self.wall_time_s, "profile_time_s": self.profile_time_s, "profile_solves": self.profile_solves,
            "profiles": self.profiles, "history": [p.record() for p in self.history],
        }


class _Evaluations:
    """Total cost at given sizes, each route solved once (in parallel), warm-started."""

    def __init__(self, problem: SizingProblem, runner, eps_mps: float, max_iterations: int, progress):
        self.problem, self.runner, self.progress = problem, runner, progress
        self.eps_mps, self.max_iterations = eps_mps, max_iterations
        self.v_start = [None] * len(problem.routes)
        self.history: list[Point] = []
        self.solves = self.scp_iterations = 0

    def __call__(self, sizes: dict[str, float], gradient: bool = True, keep: bool = True) -> Point:
        return self.batch([sizes], gradient, keep)[0]

    def batch(self, many: list[dict[str, float]], gradient: bool = True, keep: bool = True) -> list[Point]:
        """Several sizes at once, every route of each (size ``k`` of route ``i`` is job
        ``k n + i``: on a worker of its own where the runner has one), each from the nearest
        size's optimum (a day from its trips alone, :meth:`_own_starts`)."""
        p = self.problem
        n = len(p.routes)
        vehicles = [p.vehicle.resized(**{k: v for k, v in sizes.items() if k in p.sized}) for sizes in many]
        # the profiles (keep=False) walk outwards, each from its neighbour's optimum (v_start)
        starts = [self._own_starts(self._nearest_speeds(sizes) if keep else list(self.v_start)) for sizes in many]
        jobs = [RouteJob(k * n + i, spec, p.ds, vehicle, starts[k][i], gradient, self.eps_mps, self.max_iterations)
                for k, vehicle in enumerate(vehicles) for i, spec in enumerate(p.routes)]
        answers = self.runner.map(jobs)
        self.solves += len(answers)
        self.scp_iterations += sum(a["iterations"] for a in answers)
        points = []
        for k, (sizes, vehicle) in enumerate(zip(many, vehicles)):
            own = answers[k * n:(k + 1) * n]
            speeds = [a.pop("v_mps", None) for a in own]
            self.v_start = [v if v is not None else old for v, old in zip(speeds, self.v_start)]
            point = Point(dict(sizes), own, all(a["ok"] for a in own), speeds=speeds)
            if point.feasible and "charger_kw" in p.bounds:  # chosen by the day's own solve
                point.sizes["charger_kw"] = own[0]["figures"]["charger_power_kw"]
            if point.feasible:
                self._cost(point, vehicle, gradient)
            if keep:
                self.history.append(point)
            if self.progress is not None:
                shown = ", ".join(f"{k} {v:.3f}" for k, v in sizes.items())
                what = f"{point.total:.3f} EUR/100 km" if point.feasible else "not feasible"
                self.progress(f"evaluation {len(self.history)}: {shown}: {what}")
            points.append(point)
        return points

    def _own_starts(self, speeds: list) -> list:
        """A day starts from its trips driven alone at the size evaluated (``None``: the
        worker solves them, ``apps/day.trip_reference``), never from another size's optimum.
        Measured on ``examples/size_day.toml`` (inline): 8 SCP iterations for 5 evaluations
        against 15 from the nearest optimum, the same sizes: the battery's power limits and
        loss move the optimum from one size to the next (a first delta of 0.01-0.38 m/s
        from the nearest optimum, 2e-4 to 2.4e-3 from the trips alone), where the day's
        coupling (the floor binding) moves the optimum little."""
        return [None if spec.kind == "day" else v for spec, v in zip(self.problem.routes, speeds)]

    def _nearest_speeds(self, sizes: dict[str, float]) -> list:
        """Each route's start: the optimum of the feasible size evaluated nearest to ``sizes``
        (relative to the bounds; the search jumps, so the last size is often far), else the
        route's last optimum (``v_start``)."""
        p = self.problem
        done = [q for q in self.history if q.feasible and q.speeds and all(v is not None for v in q.speeds)]
        if not done:
            return list(self.v_start)
        width = {k: p.bounds[k][1] - p.bounds[k][0] for k in p.sized}
        near = min(done, key=lambda q: sum(((q.sizes[k] - sizes[k]) / width[k]) ** 2 for k in p.sized))
        return list(near.speeds)

    def _cost(self, point: Point, vehicle, gradient: bool) -> None:
        p = self.problem
        per_unit = eur_per_objective_unit(vehicle, p.prices)
        energy, grad = 0.0, {k: 0.0 for k in p.sized}
        for answer, w in zip(point.routes, p.weights):
            per_100km = 1e5 / answer["figures"]["distance_m"]
            answer["energy_cost_eur_per_100km"] = energy_cost_eur(answer["figures"], vehicle, p.prices) * per_100km
            energy += w * answer["energy_cost_eur_per_100km"]
            if gradient:
                for k in p.sized:
                    grad[k] += w * answer["sensitivities"][f"per_{k}"] * per_unit * per_100km
        point.components = component_costs(p.vehicle, p.prices, point.sizes)
        point.cost = {"total_cost_eur_per_100km": energy + sum(c["cost_eur_per_100km"] for c in point.components.values()),
                      "energy_cost_eur_per_100km": energy}
        point.cost.update({f"{name}_cost_eur_per_100km": c["cost_eur_per_100km"] for name, c in point.components.items()})
        if gradient:
            for k in p.sized:
                grad[k] += point.components[COMPONENTS[k][0]]["per_scale_eur_per_100km"]
            saving = [a["sensitivities"].get("per_common_charger_kw") for a in point.routes]
            if "charger_kw" in p.bounds and None not in saving:  # chosen inside the day's solve: what a kW
                # more saves with the power held there, and its price
                grad["charger_kw"] = point.components["charger"]["per_scale_eur_per_100km"] + sum(
                    w * g * per_unit * 1e5 / a["figures"]["distance_m"] for a, g, w in zip(point.routes, saving, p.weights))
            point.gradient = grad


def _start(problem: SizingProblem, evaluate: _Evaluations, both: bool = False) -> Point:
    """The base vehicle's sizes within the bounds, else the largest sizes; else no size in
    the bounds drives every route: an InfeasibleError naming the route and why. ``both``:
    two evaluated at once (one size on two workers): the largest (the cutting planes'
    second tangent anyway), or where a day's sized charger makes the cost's kink, a size
    beside the base (:func:`_kink_probe`)."""
    base = problem.vehicle.file_keys()
    first = {k: float(np.clip(base[k], *problem.bounds[k])) for k in problem.sized}
    largest = {k: problem.bounds[k][1] for k in problem.sized}
    second = _kink_probe(problem, first) if both else None
    if second is None:
        second = largest
    if both and second != first:
        points = evaluate.batch([first, second])
        point = next((q for q in points if q.feasible), points[-1])
    else:
        point = evaluate(first)
    if point.feasible:
        return point
    if largest != first and (not both or second != largest):
        point = evaluate(largest)
    if not point.feasible:
        bad = next(r for r in point.routes if not r["ok"])
        shown = ", ".join(f"{k} = {v:g}" for k, v in {**largest, **{k: b[1] for k, b in problem.bounds.items()
                                                                     if k not in largest}}.items())
        raise InfeasibleError(f"no size within the bounds drives every route: even at the largest ({shown}) "
                              f"route '{bad['route']}' fails: {bad['error']}")
    return point


# the start's second size where a day's sized charger makes the cost's kink: this share of
# the bounds beside the base (above it, else below)
KINK_PROBE = 0.05


def _kink_probe(problem: SizingProblem, first: dict[str, float]) -> dict[str, float] | None:
    """A second start beside the base battery scale where the sizing is one day's with its
    charger sized (the cost's kink where the charger reaches a bound, often the optimum):
    two sizes where the power is inside its bounds give its slope and curvature, from which
    the next round brackets the kink (:func:`_charger_kink`); the largest size would give
    one power, at its bound, no nearer to it. None elsewhere."""
    if problem.sized != ["battery_scale"] or len(problem.routes) != 1 or "charger_kw" not in problem.bounds:
        return None
    lo, hi = problem.bounds["battery_scale"]
    x, h = first["battery_scale"], KINK_PROBE * (hi - lo)
    y = x + h if x + h <= hi else x - h
    return {"battery_scale": float(y)} if lo <= y <= hi else None


def _optimise(problem: SizingProblem, evaluate: _Evaluations) -> tuple[int, str]:
    """Cutting planes for one size, else the model descent (``descent.py``) over the sizes'
    bounds; returns (iterations, message)."""
    keys = problem.sized
    start = _start(problem, evaluate, both=len(keys) == 1 and evaluate.runner.slots >= 2 * len(problem.routes))
    if not keys:  # charger_kw alone: the day's solve chose it
        return 0, "THE DAY'S SOLVE CHOSE THE CHARGER POWER (NOTHING ELSE SIZED)"
    if len(keys) == 1:
        return _cutting_planes(problem, evaluate, start)
    lo, hi = ([problem.bounds[k][j] for k in keys] for j in (0, 1))
    return descend(evaluate, start, keys, lo, hi, FTOL, GTOL, XTOL, MAX_EVALUATIONS)


def _lowest_of_tangents(tangents: list[tuple[float, float, float]], a: float, b: float) -> tuple[float, float]:
    """(x, value) minimising the largest of the tangents ``f + g (x - x0)`` on [a, b]: at an
    end or where two of them cross."""
    model = lambda x: max(f + g * (x - x0) for x0, f, g in tangents)  # noqa: E731
    candidates = [a, b]
    for i, (x1, f1, g1) in enumerate(tangents):
        for x2, f2, g2 in tangents[i + 1:]:
            if g1 != g2:
                x = (f2 - f1 + g1 * x1 - g2 * x2) / (g1 - g2)
                if a < x < b:
                    candidates.append(x)
    return min(((x, model(x)) for x in candidates), key=lambda t: t[1])


def _cutting_planes(problem: SizingProblem, evaluate: _Evaluations, start: Point) -> tuple[int, str]:
    """One size: Kelley's cutting planes. The cost's tangents (value and sensitivity at each
    size evaluated) bound a convex cost from below; the next size is where their maximum is
    lowest, and the search stops when the best cost is within FTOL_1D of that bound (or the
    step is below XTOL of the bounds). Where a sized charger reaches a bound the cost has a
    kink, often at the optimum (a kWh of battery and a kW of charger trade nearly linearly):
    two tangents either side find it at once, where a quasi-Newton line search zigzags.
    A size that cannot drive every route (:attr:`Point.infeasible`) moves the lower end of
    the search above it (a smaller battery is no more feasible); the next size is then
    halfway to the nearest feasible one. A size whose solve failed otherwise is a hole, not a
    wall: never asked again, a step that lands on it goes halfway to the best size instead. Where a day's sized charger is inside its bounds at one size and at a
    bound at another, the next size is a Newton step on its power instead
    (:func:`_charger_kink`), alone in its round when the step is short. Returns
    (iterations, message)."""
    key = problem.sized[0]
    lo, hi = problem.bounds[key]
    width = hi - lo
    tangents = [(p.sizes[key], p.total, p.gradient[key]) for p in evaluate.history if p.feasible]
    a, b = lo, hi
    walls = [p.sizes[key] for p in evaluate.history if p.infeasible]
    holes = [p.sizes[key] for p in evaluate.history if not p.feasible and not p.infeasible]
    a = max([a, *walls])
    iterations = 0
    pair = evaluate.runner.slots >= 2 * len(problem.routes)  # two sizes a round, on workers of their own
    while len(evaluate.history) < MAX_EVALUATIONS:
        best = min((p for p in evaluate.history if p.feasible), key=lambda p: p.total)
        x, bound = _lowest_of_tangents(tangents, a, b)
        if best.total - bound <= FTOL_1D * abs(best.total):
            return iterations, f"WITHIN {FTOL_1D:g} OF THE TANGENTS' LOWER BOUND"
        kink = _charger_kink(problem, evaluate.history, walls, _possible(tangents, a, b, best.total)) if (
            key == "battery_scale") else None
        if kink is not None:  # where a day's sized charger reaches its bound (the cost's kink)
            x = kink[0]
        elif walls and x <= a + XTOL * width:  # the tangents point at the wall: halfway to the nearest feasible size
            x = 0.5 * (a + min(t[0] for t in tangents if t[0] > a))
        if holes and min(abs(x - h) for h in holes) < XTOL * width:  # a failed solve there: towards the best
            x = 0.5 * (x + best.sizes[key])
        asked = [*(t[0] for t in tangents), *walls, *holes]
        if min(abs(x - e) for e in asked) < XTOL * width:  # never a size again
            return iterations, f"STEP BELOW {XTOL:g} OF THE BOUNDS FROM AN EVALUATED SIZE"
        iterations += 1
        trial = [x]
        if pair and kink is not None and len(kink) > 2 and min(abs(kink[2] - e) for e in [*asked, x]) >= XTOL * width:
            trial.append(kink[2])  # the kink's other side, as the power's curvature predicts it
        elif pair and not (kink is not None and kink[1]):  # a second worker: the farther half of where the optimum can still be
            second = _second_size(tangents, a, b, best.total, x, best.sizes[key])
            if second is not None and min(abs(second - e) for e in [*asked, x]) >= XTOL * width:
                trial.append(second)
        for x, point in zip(trial, evaluate.batch([{key: float(v)} for v in trial])):
            if point.feasible:
                tangents.append((x, point.total, point.gradient[key]))
            elif point.infeasible:  # a smaller size is no more feasible: the search continues above it
                walls.append(x)
                a = max(a, x)
            else:
                holes.append(x)
    return iterations, "EVALUATION LIMIT"


# a kink predicted this close to the interior size it is predicted from (a share of the
# bounds) is one Newton step from converged: its error is second order, about this share
# squared times the power's relative curvature, and one size serves the round
KINK_NEAR = 0.05


def _charger_kink(problem: SizingProblem, history: list[Point], walls: list[float],
                  possible: tuple[float, float]) -> tuple[float, bool] | None:
    """Where a day's sized charger power reaches its bound, as the battery scale moves: the
    cost's kink (left of it the power follows the battery, the charger's price in the cost's
    slope; right of it the power is held at its bound), often the optimum (the cheapest pair
    trades a kW of charger against a kWh of battery until the charger's bound). A Newton step
    on the power from the evaluated size nearest to the kink whose power is inside its
    bounds (its ``charger_kw_per_battery_scale``), towards a size whose power is at that
    bound; the next size is a little short of it on the interior side (the tangent there is
    the kink's left one). A size that could not drive the day counts as one whose power
    would exceed its upper bound: the step then heads for the smallest feasible battery.
    ``(x, one)``, ``one`` when the step is short (``KINK_NEAR``): the
    prediction is then close enough for one size a round; None where no kink is bracketed,
    or where it lies outside where the optimum can still be (``possible``). Only a sizing
    of one route, a day with a sized charger."""
    if len(problem.routes) != 1 or "charger_kw" not in problem.bounds:
        return None
    lo_kw, hi_kw = problem.bounds["charger_kw"]
    tol_kw = 1e-6 * (hi_kw - lo_kw)
    width = problem.bounds["battery_scale"][1] - problem.bounds["battery_scale"][0]
    done = [q for q in history if q.feasible]
    inside, held = [], []
    for q in done:
        power = q.sizes["charger_kw"]
        slope = q.routes[0].get("sensitivities", {}).get("charger_kw_per_battery_scale")
        if lo_kw + tol_kw < power < hi_kw - tol_kw:
            if slope is not None and np.isfinite(slope) and slope != 0.0:
                inside.append((q.sizes["battery_scale"], power, slope))
        else:
            held.append((q.sizes["battery_scale"], lo_kw if power <= lo_kw + tol_kw else hi_kw))
    held += [(x, hi_kw) for x in walls]
    lo_x, hi_x = possible
    if not held and len(inside) >= 2:
        return _kink_from_curvature(problem, done, inside, possible)
    found = None
    for x_held, bound in held:
        # interior sizes whose Newton step on the power heads for this held size
        side = [t for t in inside if (bound - t[1]) / t[2] * (x_held - t[0]) > 0]
        if not side:
            continue
        x0, power, slope = min(side, key=lambda t: abs(t[0] - x_held))  # the interior size nearest the held one
        step = (bound - power) / slope
        if abs(step) >= abs(x_held - x0):  # past the held size (the power bends the other way): halfway
            step = 0.5 * (x_held - x0)
        x = x0 + step - np.sign(step) * XTOL * width  # a little short: on the interior side
        if lo_x < x <= hi_x and (found is None or abs(step) < abs(found[2])):  # above a wall (lo_x >= it)
            found = (float(x), abs(step) <= KINK_NEAR * width, step)
    return None if found is None else found[:2]


def _kink_from_curvature(problem: SizingProblem, done: list[Point], inside: list[tuple[float, float, float]],
                         possible: tuple[float, float]) -> tuple[float, bool, float] | None:
    """Where no size evaluated holds the power at a bound yet: the bound the power heads for
    as the cost falls (the tangents' slope at the best size), reached by a Newton step from
    the interior size nearest it and, on the other side, by the cubic through the two
    nearest (their powers and slopes: the power's curvature; a pack's loss falls as 1/x, so
    the power is convex in the scale and the Newton step stops short). ``(the Newton step,
    False, the cubic's root pushed on by their distance)``: a round whose sizes bracket the
    kink, the first on the interior side. None where they do not point at a bound within
    where the optimum can still be."""
    lo_kw, hi_kw = problem.bounds["charger_kw"]
    best = min(done, key=lambda q: q.total)
    ahead = -np.sign(best.gradient["battery_scale"])  # where the cost falls
    if ahead == 0:
        return None
    near = sorted(inside, key=lambda t: -ahead * t[0])[:2]  # the two furthest that way
    (x1, p1, s1), (x0, p0, s0) = near[0], near[1]
    bound = lo_kw if s1 * ahead < 0 else hi_kw
    newton = x1 + (bound - p1) / s1
    if not (ahead * (newton - x1) > 0 and possible[0] < newton <= possible[1]):
        return None
    if x1 == x0:
        return None
    from scipy.interpolate import CubicHermiteSpline  # only here: not in every sizing's start-up

    # the cubic through (x0, p0, s0) and (x1, p1, s1), its root beyond x1 nearest to it
    (xa, pa, sa), (xb, pb, sb) = sorted([(x0, p0, s0), (x1, p1, s1)])
    roots = [r for r in CubicHermiteSpline([xa, xb], [pa, pb], [sa, sb]).solve(bound, extrapolate=True)
             if ahead * (r - x1) > 0]
    cubic = float(min(roots, key=lambda r: abs(r - x1))) if roots else newton
    far = max(newton, cubic) if ahead > 0 else min(newton, cubic)
    other = far + ahead * max(abs(cubic - newton), XTOL * (problem.bounds["battery_scale"][1]
                                                             - problem.bounds["battery_scale"][0]))
    other = float(np.clip(other, *possible))
    return float(newton), False, other


def _possible(tangents: list[tuple[float, float, float]], a: float, b: float, best: float) -> tuple[float, float]:
    """Where the optimum can still be within ``[a, b]``: every tangent ``f + g (t - x0)`` at
    most the ``best`` cost (convexity)."""
    lo, hi = a, b
    for x0, f, g in tangents:
        if g > 0:
            hi = min(hi, x0 + (best - f) / g)
        elif g < 0:
            lo = max(lo, x0 + (best - f) / g)
    return lo, hi


def _second_size(tangents: list[tuple[float, float, float]], a: float, b: float, best: float, x: float,
                 best_x: float) -> float | None:
    """Where a second size evaluated beside ``x`` (the tangents' lowest point) helps most: the
    optimum lies where the tangents' maximum is at most the best cost, an interval about
    ``x``; halfway from ``x`` to its end away from the best size (``best_x``), whose own
    tangent already bounds the side towards it. On a kink (a sized charger reaching a bound)
    this puts a tangent on each side of it in one round, where one size a round took two
    rounds to bracket it."""
    lo, hi = _possible(tangents, a, b, best)
    far = hi if x >= best_x else lo
    return None if far == x else 0.5 * (x + far)


def _profiles(problem: SizingProblem, evaluate: _Evaluations, best: Point, points: int) -> dict[str, list[dict]]:
    """Total cost along each size through the optimum (the others held there), each side
    walked outwards from the optimum so that every solve starts from its neighbour's."""
    out = {}
    for key in problem.sized:
        lo, hi = problem.bounds[key]
        x0 = best.sizes[key]
        values = np.linspace(lo, hi, points)
        values = values[np.abs(values - x0) > 1e-6 * (hi - lo)]
        rows = [{"value": x0, "total_cost_eur_per_100km": best.total, "feasible": True}]
        for side in (values[values < x0][::-1], values[values > x0]):
            evaluate.v_start = list(best.speeds)
            for x in side:
                p = evaluate({**best.sizes, key: float(x)}, gradient=False, keep=False)
                rows.append({"value": float(x), "total_cost_eur_per_100km": p.total if p.feasible else None,
                             "feasible": p.feasible})
        out[key] = sorted(rows, key=lambda r: r["value"])
    return out


def size(routes=("braunschweig",), bounds=None, cost=None, *, days=(), weights=None, ds: float = DEFAULT_DS_M,
         vehicle=None,
         workers: int | None = None, scheduler=None, base_dir: str | Path | None = None,
         profile_points: int = 0, eps_mps: float = DEFAULT_EPS_MPS, max_iterations: int = DEFAULT_MAX_ITERATIONS,
         progress: Callable[[str], None] | None = None, where: str = "size") -> SizeResult:
    """Choose the component sizes within ``bounds`` that minimise the total cost per 100 km.

    Parameters
    ----------
    routes : str, Path, Route, or a list of them
        Bundled cycle or line names, cycle CSVs, route TOMLs (as :func:`socp.sweep`).
    days : str, Path or a list of them
        Day files (``socp day``), each solved as one route, weighted as the routes.
    bounds : dict
        ``{"battery_scale": [lower, upper], "generator_scale": [lower, upper],
        "charger_kw": [lower, upper]}``, any of them: a scale 1 is the base vehicle's
        component (``Vehicle.resized``); ``charger_kw`` is the common power of one day's
        chargers (kW), chosen inside that day's convex problem at its annualised price.
    cost : dict or Prices
        ``battery_eur_per_kwh`` (per kWh of ``battery_energy_max_kwh`` x scale),
        ``charger_eur_per_kw`` (per kW of the day's common charger power),
        ``generator_eur_per_kw`` (per kW of ``egu_power_max_kw`` x scale), the energy prices
        the powertrain needs (``fuel_eur_per_l``, ``hydrogen_eur_per_kg``,
        ``electricity_eur_per_kwh``: the grid, battery energy through the vehicle's
        ``charger_efficiency``), ``service_years``, ``interest_rate``, ``annual_km``.
    weights : list of float
        One per route (default equal), normalised to sum 1: the energy cost per 100 km is
        their weighted mean.
    ds, vehicle, base_dir
        Node spacing (m), base vehicle (Vehicle, mapping of file keys or TOML path), folder
        relative route paths resolve against.
    workers, scheduler
        Routes of an evaluation in parallel: ``workers`` processes (default: every core, at
        most one per route; 0: this process), or on Dask (an address, a ``Client`` or
        ``"local-cluster"``).
    profile_points : int
        With 2 or more, also the total cost at that many sizes across each size's bounds,
        the others at the optimum (``result.profiles``; the figure of ``socp size``).
    progress : callable
        ``progress(text)`` after every evaluation.

    Returns
    -------
    SizeResult
        ``result.sizes``, ``result.best.cost`` (breakdown), ``result.to_dict()`` (the JSON).
        Raises InfeasibleError when no size within the bounds drives every route.
    """
    problem = sizing_problem(routes if routes is not None else (), bounds, cost, days=days, weights=weights, ds=ds,
                             vehicle=vehicle, base_dir=base_dir, where=where)
    begin = time.perf_counter()
    # one size: the first round evaluates two sizes at once, where there are workers for it
    runner = route_runner(len(problem.routes), workers, scheduler, jobs=len(problem.routes) * (
        2 if len(problem.sized) == 1 else 1))
    aborted = True
    try:
        evaluate = _Evaluations(problem, runner, eps_mps, max_iterations, progress)
        iterations, message = _optimise(problem, evaluate)
        best = min((p for p in evaluate.history if p.feasible), key=lambda p: p.total)
        wall, solves, scp_iterations = time.perf_counter() - begin, evaluate.solves, evaluate.scp_iterations
        profiles = _profiles(problem, evaluate, best, profile_points) if profile_points >= 2 else {}
        aborted = False
    finally:
        runner.close(abort=aborted)
    method = {0: "none", 1: "cutting planes"}.get(len(problem.sized), METHOD)
    return SizeResult(problem, best, evaluate.history, iterations, message, solves, scp_iterations, wall, profiles,
                      time.perf_counter() - begin - wall, evaluate.solves - solves, method)


__all__ = ["PROFILE_POINTS", "Point", "SizeResult", "size"]
