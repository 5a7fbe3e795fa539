"""Polish a near-optimal point of a conic problem into its exact optimum (OSQP-style).

From a warm point ``x0`` (the SCP's last power split, say), guess which rows bind: a
nonnegative row where its slack is small, a second-order cone where its point is on the
boundary (the battery-loss cones of a re-drive bind on every segment). With that active set
the optimality conditions are a smooth system: the binding linear rows are equalities, a
binding cone ``s = b - A_j x`` is the nonlinear equality ``g_j = (s0^2 - |s_u|^2) / 2 = 0``
with dual ``z_j = lambda_j J s_j`` (``J = diag(1, -1, -1)``), and

    P x + q + A_E' y_E + sum_j lambda_j A_j' J s_j = 0.

Each Newton step solves ``[[H, G'], [G, 0]] [dx; nu] = [-(P x + q); r]`` (``G`` the binding
rows, ``r`` their residuals, ``H = P - sum_j lambda_j A_j' J A_j``, positive semidefinite
here), factorised with qdldl (``kkt.factor_quasi_definite``). A row the solution violates
joins the active set and one whose multiplier has the wrong sign leaves it (a primal-dual
active-set step); a few rounds at most. The result is accepted only when primal feasibility,
dual feasibility and complementarity hold to ``TOL`` relative (``check``); otherwise the
caller solves afresh.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..assemble import ConicProblem
from ..errors import SolverError
from .kkt import factor_quasi_definite, refined_solve

TOL = 1e-9  # relative: primal and dual feasibility and complementarity of an accepted point
GUESS = 1e-6  # a row binds in the first guess where its slack is below this, relative
# a round whose binding rows are still off by more than this (relative) after its Newton steps
# has a set that cannot hold (inconsistent, or a direction left free ran away): give up
LOST = 1e-2
MAX_ROUNDS = 6  # active-set corrections before giving up
MAX_NEWTON = 10  # Newton steps per active set
# refinement steps of the multipliers' least squares (dependent rows make it near-singular)
NNLS_REFINE = 10
J3 = np.array([1.0, -1.0, -1.0])


@dataclass
class Polished:
    """The polished point, or why there is none (``ok`` False: the caller falls back)."""

    ok: bool
    x: np.ndarray | None = None
    z: np.ndarray | None = None
    reason: str = ""
    rounds: int = 0
    newton_steps: int = 0
    residuals: dict = field(default_factory=dict)  # relative: primal, dual, gap


def _scales(problem: ConicProblem, x: np.ndarray) -> np.ndarray:
    """Per row: what its slack is judged against (1 + |b| + |A x|)."""
    return 1.0 + np.abs(problem.b) + np.abs(problem.A) @ np.abs(x)


def cone_gap(s: np.ndarray) -> np.ndarray:
    """``s0 - |s_u|`` of each 3-d cone (rows of ``s``, ``(k, 3)``): negative outside."""
    return s[:, 0] - np.hypot(s[:, 1], s[:, 2])


class _Rows:
    """The problem's rows split by cone, with the matrices a Newton step needs."""

    def __init__(self, problem: ConicProblem):
        self.p = problem
        self.nz, self.nn, self.nc = problem.n_zero, problem.n_nonneg, problem.n_soc
        A = problem.A.tocsr()
        self.A = A
        self.A_cone = A[self.nz + self.nn:]
        self.P = (problem.P + sp.triu(problem.P, 1).T).tocsr()
        self.cone_of = np.repeat(np.arange(self.nc), 3)

    def slacks(self, x):
        return self.p.b - self.A @ x

    def kkt(self, x, linear, tight, lam):
        """``K``, its upper triangle and the right-hand side of one Newton step."""
        n, nz, nn = self.p.n, self.nz, self.nn
        s = self.slacks(x)
        sc = s[nz + nn:].reshape(-1, 3)
        t = np.flatnonzero(tight)
        W = sp.csr_matrix(((sc[t] * J3).ravel(), (np.repeat(np.arange(t.size), 3), (3 * t[:, None] + np.arange(3)).ravel())),
                          shape=(t.size, 3 * self.nc))
        D = W @ self.A_cone
        curv = np.zeros(3 * self.nc)
        curv[(3 * t[:, None] + np.arange(3)).ravel()] = -(lam[t][:, None] * J3).ravel()
        H = self.P + (self.A_cone.T @ sp.diags(curv) @ self.A_cone)
        rows = np.flatnonzero(linear)
        G = sp.vstack([self.A[rows], D], format="csr")
        g = 0.5 * (sc[t] ** 2 @ J3)
        r = np.concatenate([-(self.P @ x + self.p.q), s[rows], g])
        K = sp.bmat([[H, G.T], [G, None]], format="csc")
        return K, sp.triu(K, format="csc"), r, rows, t

    def duals(self, x, rows, t, nu, lam_t):
        """Clarabel's ``z`` of the point: the multipliers of the binding rows, 0 elsewhere."""
        z = np.zeros(self.p.m)
        z[rows] = nu
        s = self.slacks(x)[self.nz + self.nn:].reshape(-1, 3)
        zc = np.zeros_like(s)
        zc[t] = lam_t[:, None] * s[t] * J3
        z[self.nz + self.nn:] = zc.ravel()
        return z


def check(problem: ConicProblem, x: np.ndarray, z: np.ndarray, tol: float = TOL) -> dict:
    """Relative residuals of the optimality conditions at ``(x, z)``: primal feasibility
    (zero rows, nonnegative rows, cones), dual feasibility (stationarity ``P x + q + A'z``,
    ``z`` in the dual cone), complementarity (``s_i z_i`` of every row and cone, and their sum,
    against the objective); ``ok`` when all are below ``tol``."""
    nz, nn = problem.n_zero, problem.n_nonneg
    s = problem.b - problem.A @ x
    scale = _scales(problem, x)
    lin = slice(nz, nz + nn)
    sc, zc = s[nz + nn:].reshape(-1, 3), z[nz + nn:].reshape(-1, 3)
    cscale = scale[nz + nn:].reshape(-1, 3).max(axis=1)
    primal = max(np.max(np.abs(s[:nz]) / scale[:nz], initial=0.0),
                 np.max(-s[lin] / scale[lin], initial=0.0),
                 np.max(-cone_gap(sc) / cscale, initial=0.0))
    Px = problem.P @ x + problem.P.T @ x - problem.P.diagonal() * x
    grad = Px + problem.q
    Az = problem.A.T @ z
    zmax = max(1.0, float(np.max(np.abs(z), initial=0.0)))
    dual = max(float(np.max(np.abs(grad + Az) / (1.0 + np.abs(grad) + np.abs(problem.A).T @ np.abs(z)), initial=0.0)),
               float(np.max(-z[lin], initial=0.0)) / zmax,
               float(np.max(-cone_gap(zc), initial=0.0)) / zmax)
    objective = 0.5 * float(x @ Px) + float(problem.q @ x)
    # complementarity row by row (the sum alone is blind to a move along the objective's null space)
    per_row = np.concatenate([np.abs(s[lin] * z[lin]), np.abs(np.einsum("ij,ij->i", sc, zc))])
    gap = max(abs(float(s[nz:] @ z[nz:])), float(np.max(per_row, initial=0.0))) / (1.0 + abs(objective))
    return {"primal": primal, "dual": dual, "gap": gap, "ok": max(primal, dual, gap) <= tol}


def _dual_estimate(rows: _Rows, x, linear, tight):
    """Least-squares multipliers of the guessed binding rows at ``x`` (the cones' curvature
    in the first Newton step needs them)."""
    K, _, r, *_ = rows.kkt(x, linear, tight, np.zeros(rows.nc))
    n = rows.p.n
    k = K.shape[0] - n
    G = K[n:, :n]
    M = sp.bmat([[sp.identity(n), G.T], [G, None]], format="csc")
    factor = factor_quasi_definite(sp.triu(M, format="csc"), n, "polish")
    u = factor.solve(np.concatenate([r[:n], np.zeros(k)]))
    return u[n:]


def nonnegative_multipliers(G: sp.csr_matrix, g: np.ndarray, signed: np.ndarray, rounds: int = 20):
    """``nu`` minimising ``|G' nu + g|`` with ``nu >= 0`` where ``signed`` (a primal-dual
    active-set method on the bound-constrained least squares); returns ``nu`` and the
    gradient of ``|G' nu + g|^2 / 2`` there (positive where a multiplier held at 0 would go
    negative).
    Where the binding rows are dependent (a row and its mirror, a pinned plateau of the
    battery), the least-norm multipliers take either sign: these have the signs of a dual."""
    n, k = G.shape[1], G.shape[0]
    bound = np.zeros(k, bool)
    nu = np.zeros(k)
    for _ in range(rounds):
        keep = sp.diags((~bound).astype(float))
        Gf = keep @ G
        M = sp.bmat([[sp.identity(n), Gf.T], [Gf, -sp.diags(np.where(bound, 1.0, 0.0))]], format="csc")
        factor = factor_quasi_definite(sp.triu(M, format="csc"), n, "polish")
        u = refined_solve(factor, M, np.concatenate([-g, np.zeros(k)]), steps=NNLS_REFINE)
        w, nu = u[:n], np.where(bound, 0.0, u[n:])
        grad = -(G @ w)  # d/d nu of 1/2 |G' nu + g|^2
        new = signed & (nu - grad <= 0.0)
        if np.array_equal(new, bound):
            break
        bound = new
    return nu, grad


def first_guess(problem: ConicProblem, x: np.ndarray, tight_cones: bool = False) -> np.ndarray:
    """The rows that bind at ``x`` by their slacks (``GUESS``); every cone with
    ``tight_cones`` (the battery-loss cones of a re-drive bind on every segment)."""
    nz, nn = problem.n_zero, problem.n_nonneg
    s, scale = problem.b - problem.A @ x, _scales(problem, x)
    out = np.zeros(problem.m, bool)
    out[:nz + nn] = s[:nz + nn] <= GUESS * scale[:nz + nn]
    if tight_cones:
        out[nz + nn:] = True
    else:
        near = cone_gap(s[nz + nn:].reshape(-1, 3)) <= GUESS * scale[nz + nn:].reshape(-1, 3).max(axis=1)
        out[nz + nn:] = np.repeat(near, 3)
    return out


def polish(problem: ConicProblem, x0: np.ndarray, binding: np.ndarray | None = None,
           max_rounds: int = MAX_ROUNDS, tol: float = TOL, cones_bind: bool = False) -> Polished:
    """The exact optimum of ``problem`` near ``x0`` by Newton steps on its active set.

    ``binding``: a first guess of the binding rows (bool per row, ``first_guess``'s by
    default; zero-cone rows always bind, a cone binds where its rows are marked). Never
    raises on a failure to converge: ``ok`` is then False and ``reason`` says why.
    ``cones_bind``: every cone binds throughout (the battery-loss cones of a re-drive: where
    one could be slack, at a brake, the optimum is not unique, and the one with the cone
    tight is the one without unphysical loss); an active-set step never frees one."""
    rows = _Rows(problem)
    nz, nn, nc, n = rows.nz, rows.nn, rows.nc, problem.n
    lin = slice(nz, nz + nn)
    x = np.asarray(x0, float).copy()
    binding = first_guess(problem, x) if binding is None else np.asarray(binding, bool)
    linear = binding.copy()
    linear[:nz], linear[nz + nn:] = True, False
    tight = np.ones(nc, bool) if cones_bind else binding[nz + nn:].reshape(-1, 3).any(axis=1)
    out = Polished(ok=False)
    try:
        lam = np.zeros(nc)
        lam[tight] = _dual_estimate(rows, x, linear, tight)[int(linear.sum()):]
        for out.rounds in range(1, max_rounds + 1):
            x, lam = _newton(rows, x, linear, tight, lam, out)
            # multipliers with the signs of a dual: where binding rows are dependent (a row and
            # its mirror, a battery plateau pinned twice) the least-norm ones take either sign
            K, _, r, lin_rows, t = rows.kkt(x, linear, tight, lam)
            G = K[n:, :n].tocsr()
            signed = np.concatenate([lin_rows >= nz, np.ones(t.size, bool)])
            nu, grad = nonnegative_multipliers(G, -r[:n], signed)
            lam = np.zeros(nc)
            lam[t] = nu[lin_rows.size:]
            z = rows.duals(x, lin_rows, t, nu[:lin_rows.size], lam[t])
            out.residuals = check(problem, x, z, tol)
            if out.residuals["ok"]:
                out.ok, out.x, out.z = True, x, z
                return out
            # an active-set step: violated rows bind; a multiplier held at 0 that wants to go
            # negative lets its row go
            s, scale = rows.slacks(x), _scales(problem, x)
            missed = max(np.max(np.abs(s[linear]) / scale[linear], initial=0.0),
                         np.max(np.abs(0.5 * (s[nz + nn:].reshape(-1, 3)[tight] ** 2 @ J3)), initial=0.0))
            if missed > LOST:
                out.reason = f"round {out.rounds}: Newton's method lost the binding rows (residual {missed:.3g})"
                return out
            want = signed & (nu <= 0.0) & (grad > tol * max(1e-300, float(np.max(np.abs(grad)))))
            # a set that cannot hold (a coasting kink: the force balance and both of the EM's
            # demand rows at a wheel force of 1e-6 kN) leaves a compromise: a binding row it
            # leaves strictly satisfied does not bind. Only once the set holds do multipliers
            # say which rows leave (a row and its mirror must not both go in one round)
            drop = np.zeros(problem.m, bool)
            drop[lin] = linear[lin] & (s[lin] > tol * scale[lin])
            loose_c = tight & (cone_gap(s[nz + nn:].reshape(-1, 3)) > tol * scale[nz + nn:].reshape(-1, 3).max(axis=1))
            if cones_bind:
                loose_c[:] = False
            if not (drop.any() or loose_c.any()):
                drop[lin_rows[want[:lin_rows.size]]] = True
            add = np.zeros(problem.m, bool)
            add[lin] = ~linear[lin] & (s[lin] < -tol * scale[lin])
            add_c = ~tight & (cone_gap(s[nz + nn:].reshape(-1, 3)) < -tol * scale[nz + nn:].reshape(-1, 3).max(axis=1))
            drop_c = loose_c.copy()
            if not (drop.any() or loose_c.any()):
                drop_c[t[want[lin_rows.size:]]] = True
            if cones_bind:
                drop_c[:] = False
            if not (add.any() or drop.any() or add_c.any() or drop_c.any()):
                out.reason = f"the Newton steps stalled with residuals {out.residuals}"
                return out
            linear = (linear | add) & ~drop
            tight = (tight | add_c) & ~drop_c
    except SolverError as err:
        out.reason = str(err)
        return out
    out.reason = f"no consistent active set in {max_rounds} rounds (residuals {out.residuals})"
    return out


def _newton(rows: _Rows, x, linear, tight, lam, out: Polished):
    """Newton steps on the optimality conditions of one active set, to a step of round-off."""
    n, nc = rows.p.n, rows.nc
    for _ in range(MAX_NEWTON):
        K, upper, r, lin_rows, t = rows.kkt(x, linear, tight, lam)
        u = refined_solve(factor_quasi_definite(upper, n, "polish"), K, r)
        out.newton_steps += 1
        dx = u[:n]
        x = x + dx
        lam = np.zeros(nc)
        lam[t] = u[n + lin_rows.size:]
        if np.max(np.abs(dx)) <= 1e-13 * (1.0 + np.max(np.abs(x))):
            break
    return x, lam
