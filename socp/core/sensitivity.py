"""Sensitivities of the SCP's fixed point to budgets, component sizes and chargers.

What is differentiated is the fixed point, not the last convex problem: the SCP stops where
the optimum ``u = (x, y)`` of the problem linearised at ``v_r`` has the speeds ``v_r``,
``F(u; data(v_r, p)) = 0`` with ``v_r = V(x)`` (``F`` the KKT conditions, ``V`` the node
speeds ``sqrt(z)``). Its objective ``J`` (the convex objective, exact at the reference)
moves with a parameter ``p`` as

    dJ/dp = dJ/dp|_u - lambda' dF/dp|_u,   (K + C)' lambda = dJ/du,

``K`` the KKT matrix of the converged problem (``kkt.py``, factorised with qdldl) and
``C = dF/d data . d data/d v_r . dV/dx`` how the linearisation moves with the reference
(``assemble/reference_derivative.py``). ``C = 0`` is the envelope theorem on the last convex
problem (``lambda = (0, -y)``: the Lagrangian); it misses 3-22 % (docs/method.md). One
factorisation and a few GMRES steps preconditioned by it (``gmres.py``) give ``lambda`` for every
parameter; ``dF/dp`` and ``dJ/dp`` at fixed ``u`` are central differences of the problem
re-assembled at ``p +- h`` (the same pattern), the point carried into its units.

The objective is the run's headline figure: fuel in MJ (generator powertrains), battery
energy in kWh (battery-electric) or cost in EUR (plug-in).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..assemble import ConicProblem, build_scp_problem
from ..assemble.chargers import common_power_rows
from ..assemble.energy_offset import move_point
from ..assemble.reference_derivative import reference_derivative
from ..errors import SolverError
from ..model import Grid, InputError, Vehicle
from ..model.units import KWH_J
from .gmres import gmres
from .kkt import KktSystem

RELATIVE_STEP = 1e-4  # of the parameter, central differences of the re-assembled data
GMRES_RTOL = 1e-10
GMRES_MAX_STEPS = 60  # 6-10 were needed on the lines tried
# |dP/d(P's stationarity)| below which the binding rows without P's own fix it (kW per kJ/kW;
# 0.4-18 where it was free, 3e-12 where the battery floor fixed it): no derivative below
PINNED = 1e-8


@dataclass
class DualPoint:
    """The last convex solve of a converged SCP: where the sensitivities are taken."""

    x: np.ndarray  # its optimum
    z: np.ndarray  # its duals (Clarabel's z), every row of the full problem
    v_ref: np.ndarray  # the reference speeds it was linearised at (m/s, per node)
    use_numba: bool = True
    tangent_waits: np.ndarray | None = None  # the waits its problem counted on tangents (``ScpSolver``)


@dataclass
class Sensitivities:
    """Marginal objective (``objective_unit`` per unit of each parameter) at the fixed point;
    a size a powertrain does not have, or one not asked for, is None."""

    objective_unit: str  # "MJ", "kWh" or "EUR"
    per_budget_s: list  # per second of each interval's budget
    per_battery_scale: float | None = None
    per_battery_energy_max_kwh: float | None = None
    per_mass_kg: float | None = None
    per_generator_scale: float | None = None
    per_egu_power_max_kw: float | None = None
    per_charger_kw: list | None = None  # per kW of each charger of the route (not a common one)
    # per kW of the chargers' common power, held there: each charger's moved together, or a
    # sized common power's (its own price left out: the energy a kW more saves); none for a
    # minimised one (``--min-charger``) nor a sized one the battery floor fixes: no interior below
    per_common_charger_kw: float | None = None
    # a sized common charger power: how the day's optimum moves it with the battery scale (kW
    # per unit of scale; 0 where a bound holds it). Where the battery floor fixes it, it is the
    # smallest power that battery allows: a sizing finds from it where the power reaches its
    # bound, the kink of the cost (apps/sizing/search.py)
    charger_kw_per_battery_scale: float | None = None
    # "fixed point"; "envelope" when asked for, or "envelope (why)" where the fixed point's
    # system could not be solved (the figures are then the last convex problem's)
    method: str = "fixed point"
    gmres_steps: int = 0  # preconditioned GMRES steps of the adjoint

    def as_dict(self) -> dict:
        """The figures that exist, as JSON takes them (``summary()``)."""
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}


def objective_unit(vehicle: Vehicle) -> tuple[str, float]:
    """The headline unit of the objective and its size in the objective's kJ (the
    powertrain's, ``model/powertrains/``)."""
    return vehicle.kind.objective_unit(vehicle)


def _entry_columns(M: sp.csc_matrix) -> np.ndarray:
    return np.repeat(np.arange(M.shape[1]), np.diff(M.indptr))


def _linearisation_coupling(problem: ConicProblem, x: np.ndarray, y: np.ndarray, v_ref: np.ndarray):
    """``dF/dv_r`` ((n + m) x nodes, sparse) and ``dJ/dv_r`` (per node) at ``(x, y)``."""
    n, m, nodes = problem.n, problem.m, v_ref.size
    d = reference_derivative(problem, v_ref)
    A, P = problem.A, problem.P
    a_row, a_col = A.indices[d.a.pos], _entry_columns(A)[d.a.pos]
    p_row, p_col = P.indices[d.p.pos], _entry_columns(P)[d.p.pos]
    off = p_row != p_col  # P is upper triangular: an off-diagonal entry acts both ways
    rows = [a_col, n + a_row, n + d.b.pos, p_row, p_col[off]]
    cols = [d.a.node, d.a.node, d.b.node, d.p.node, d.p.node[off]]
    vals = [d.a.val * y[a_row], d.a.val * x[a_col], -d.b.val, d.p.val * x[p_col], d.p.val[off] * x[p_row[off]]]
    Fv = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n + m, nodes))
    Jv = np.bincount(d.p.node, weights=np.where(off, 1.0, 0.5) * d.p.val * x[p_row] * x[p_col], minlength=nodes)
    return Fv, Jv


class _Adjoint:
    """``(K + C)'`` of the module docstring at the fixed point ``(x, y)`` of ``problem``
    (linearised at ``v_ref``, no proximal term): applied, and solved by GMRES preconditioned
    by the factor of ``K``."""

    def __init__(self, problem: ConicProblem, x: np.ndarray, y: np.ndarray, v_ref: np.ndarray):
        n = self.n = problem.n
        self.kkt = KktSystem(problem, x, y)
        Fv, Jv = _linearisation_coupling(problem, x, y, v_ref)
        Dv = problem.layout.speed_jacobian(x)  # nodes x n
        self.Ct = (Dv.T @ Fv.T).tocsr()  # n x (n + m): C' restricted to its nonzero (x) rows
        self.g = np.concatenate([problem.P @ x + sp.triu(problem.P, 1).T @ x + problem.q + Dv.T @ Jv,
                                 np.zeros(problem.m)])

    def apply(self, lam: np.ndarray) -> np.ndarray:
        out = self.kkt.matvec(lam)
        out[:self.n] += self.Ct @ lam
        return out

    def solve(self, rhs: np.ndarray) -> tuple[np.ndarray, int]:
        lam, steps, converged = gmres(self.apply, self.kkt.precondition, rhs, self.kkt.precondition(rhs), GMRES_RTOL,
                                      GMRES_MAX_STEPS)
        if not converged:
            raise SolverError(f"sensitivities: GMRES on the fixed point's KKT system did not converge in {steps} "
                              f"steps", "gmres")
        return lam, steps


def fixed_point_adjoint(problem: ConicProblem, x: np.ndarray, y: np.ndarray, v_ref: np.ndarray) -> tuple[np.ndarray, int]:
    """``lambda`` of the module docstring at the fixed point ``(x, y)`` of ``problem``
    (linearised at ``v_ref``, no proximal term), and the GMRES steps it took."""
    adjoint = _Adjoint(problem, x, y, v_ref)
    return adjoint.solve(adjoint.g)


def _held_power_slope(problem: ConicProblem, adjoint: _Adjoint | None, lam: np.ndarray, x, s, y
                      ) -> tuple[float | None, np.ndarray | None, int]:
    """``dJ/dp`` (kJ per kW) of the problem with its common charger power column ``P`` held
    at ``p`` (its value at the fixed point), and GMRES steps. Where a bound row holds ``P``
    (it binds), that row's right-hand side is ``p``: ``-lambda' dF/dp`` there. Inside its
    bounds, holding ``P`` is one more zero-cone row ``P = p`` (dual ``mu``): the bordered
    system ``[[M, e], [e', 0]] (lambda, mu) = (g, 0)`` (``M = (K + C)'``, ``e`` the unit vector
    of ``P``) gives ``mu = a_P / c_P`` for ``a = M^-1 g`` (``lam``) and ``c = M^-1 e``, and
    ``dJ/dp = mu`` (that row's residual ``P - p``). The envelope (``adjoint`` None): ``mu = 0``.
    None where the other binding rows fix ``P`` (``c_P`` vanishes): the power is the smallest
    the problem allows (the battery floor binds), with no interior below it. Also ``c``
    (None where a bound holds ``P``, or without ``adjoint``): ``dP/dq = -c' dF/dq`` for any parameter ``q``, the
    fixed point followed (``(K + C) du = -dF/dq``, its component ``P``)."""
    col, bounds = common_power_rows(problem)
    n = problem.n
    for row, sign in bounds:  # sign: d(right-hand side)/dp
        if y[row] > s[row]:  # binds
            return float(lam[n + row] * sign), None, 0
    if adjoint is None:
        return 0.0, None, 0
    e = np.zeros(n + problem.m)
    e[col] = 1.0
    c, steps = adjoint.solve(e)
    if abs(c[col]) < PINNED:  # the other binding rows fix P: the smallest power the day allows
        return None, c, steps
    return float(lam[col] / c[col]), c, steps


def _objective_and_residual(problem: ConicProblem, x, y, s, lam, objective: bool = True) -> float:
    """``J - lambda' F`` of ``problem`` at ``(x, y, s)`` (``-lambda' F`` without ``objective``)."""
    P = problem.P
    Px = P @ x + sp.triu(P, 1).T @ x
    J = 0.5 * x @ Px + problem.q @ x + problem.constant_kj if objective else 0.0
    n = problem.n
    return float(J - lam[:n] @ (Px + problem.q + problem.A.T @ y) - lam[n:] @ (problem.A @ x + s - problem.b))


def sensitivities(grid: Grid, vehicle: Vehicle, point: DualPoint, keys=None, envelope: bool = False) -> Sensitivities:
    """Marginal objective per unit of each budget (per s), size (per kWh, kW, kg, unit of
    scale) and charger (per kW) at the SCP's fixed point ``point``; ``keys`` (e.g.
    ``("per_battery_scale",)``) computes only those sizes (each costs two re-assemblies).
    ``envelope=True``: the envelope theorem on the last convex problem instead (``C = 0``,
    the method before this one; for comparisons)."""
    unit, kj_per_unit = objective_unit(vehicle)
    v_ref = np.asarray(point.v_ref, float)
    base = build_scp_problem(grid, vehicle, v_ref, use_numba=point.use_numba, tangent_waits=point.tangent_waits)
    x, y = np.asarray(point.x, float), np.asarray(point.z, float)
    s = base.b - base.A @ x
    lam, steps, method = np.concatenate([np.zeros(base.n), -y]), 0, "envelope"
    adjoint = None
    if not envelope:
        try:
            adjoint = _Adjoint(base, x, y, v_ref)
            lam, steps = adjoint.solve(adjoint.g)
            method = "fixed point"
        except SolverError as exc:  # figures still, the envelope's, saying why
            adjoint, method = None, f"envelope ({exc})"
    here = _objective_and_residual(base, x, y, s, lam)

    built = {}  # (field, value) -> the problem re-assembled there and the point in its units

    def value_at(make, v: float, field: str | None, weights: np.ndarray, objective: bool) -> float:
        if (field, v) not in built:
            problem = build_scp_problem(*make(v), v_ref, use_numba=point.use_numba, tangent_waits=point.tangent_waits,
                                        like=base)  # the same pattern: its CSC order, not a sort
            # the moved pack may have another battery-energy offset and window row scale
            moved = (problem, *move_point(x, y, base, problem, s))
            if field is None:
                return _objective_and_residual(*moved, weights, objective)
            built[(field, v)] = moved
        return _objective_and_residual(*built[(field, v)], weights, objective)

    def derivative(make, value: float, scale: float = 1.0, weights=None, field: str | None = None,
                   affine: bool = False) -> float:
        """Central difference of ``J - lambda' F`` in the parameter (of ``-weights' F``, in the
        problem's own units, where ``weights`` are given), one-sided where one side is not a
        valid input (``make(value)`` raises InputError), or where the data are ``affine`` in
        the parameter (one re-assembly is then the exact slope). With ``field``, the
        re-assembled problems are kept for another derivative in that parameter."""
        h = RELATIVE_STEP * max(abs(value), 1e-9)
        objective = weights is None
        weights = lam if objective else weights
        sides = []
        for v in ((value + h,) if affine else (value + h, value - h)):
            try:
                sides.append(value_at(make, v, field, weights, objective))
            except InputError:  # e.g. a window moved past a start charge given at its top
                sides.append(None)
        up, down = sides if len(sides) == 2 else (sides[0], None)
        if up is None and down is None:
            return float("nan")
        at = here if objective else _objective_and_residual(base, x, y, s, weights, False)
        slope = (up - down) / (2 * h) if up is not None and down is not None else (
            (up - at) / h if down is None else (at - down) / h)
        return slope * scale / (kj_per_unit if objective else 1.0)

    n = base.n
    schedule = np.arange(base.m)[base.layout.block("schedule")]
    if grid.route.keeps_timetable:  # the budgets also set the waits at the stops
        def with_budget(j):
            return lambda T: (dataclasses.replace(grid, budget_s=np.where(np.arange(grid.n_intervals) == j, T, grid.budget_s)), vehicle)
        # a budget is a right-hand side, and the wait it sets enters the rows linearly (its
        # constant part, ``assemble/stops.py``): the data are affine in it, one side suffices
        per_budget = [derivative(with_budget(j), float(grid.budget_s[j]), affine=True) for j in range(grid.n_intervals)]
    else:  # only the schedule rows' right-hand side: -dF/dT_j is that row's unit vector
        per_budget = (lam[n + schedule] / kj_per_unit).tolist()
    out = Sensitivities(objective_unit=unit, per_budget_s=per_budget, method=method, gmres_steps=steps)

    entries = [("per_battery_scale", "battery_scale", 1.0), ("per_battery_energy_max_kwh", "battery_energy_max_j", KWH_J),
               ("per_mass_kg", "mass_kg", 1.0)]
    if vehicle.has_generator:
        entries += [("per_generator_scale", "generator_scale", 1.0), ("per_egu_power_max_kw", "egu_power_max_w", 1e3)]
    def make_vehicle(f):
        return lambda v: (grid, vehicle.replace(**{f: v}))

    for key, field, scale in entries:
        if keys is None or key in keys:
            setattr(out, key, derivative(make_vehicle(field), getattr(vehicle, field), scale, field=field))
    chargers = grid.route.chargers
    if chargers is not None and chargers.n and (keys is None or {"per_charger_kw", "per_common_charger_kw",
                                                                  "charger_kw_per_battery_scale"} & set(keys)):
        if not chargers.common:
            def with_chargers(which):  # those chargers' power moved by the same amount from their mean
                mean = float(np.mean(chargers.power_w[which]))

                def make(p):
                    power = chargers.power_w + np.where(which, p - mean, 0.0)
                    route = dataclasses.replace(grid.route, chargers=dataclasses.replace(chargers, power_w=power))
                    return dataclasses.replace(grid, route=route), vehicle
                return make, mean
            if keys is None or "per_charger_kw" in keys:
                out.per_charger_kw = [derivative(*with_chargers(np.arange(chargers.n) == i), 1e3)
                                      for i in range(chargers.n)]
            if keys is None or "per_common_charger_kw" in keys:  # every charger a kW more: one difference
                out.per_common_charger_kw = derivative(*with_chargers(np.ones(chargers.n, bool)), 1e3)
        elif chargers.sizing is not None:
            try:
                slope, c, more = _held_power_slope(base, adjoint, lam, x, s, y)
                out.gmres_steps += more
                col, _ = common_power_rows(base)
                if slope is not None:  # its own price left out
                    out.per_common_charger_kw = (slope - float(base.q[col])) / kj_per_unit
                if keys is None or "charger_kw_per_battery_scale" in keys:
                    # P is in kW in its column (assemble/chargers.py): dP/dq = -c' dF/dq; no c: a bound
                    # holds P (0), or the envelope's figures (no fixed-point system: none)
                    out.charger_kw_per_battery_scale = None if adjoint is None else 0.0 if c is None else derivative(
                        make_vehicle("battery_scale"), vehicle.battery_scale, weights=c, field="battery_scale")
            except SolverError:  # the bordered system not solved: no figure rather than a wrong one
                pass
    return out
