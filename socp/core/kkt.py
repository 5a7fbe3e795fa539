"""The KKT system of a solved conic problem, linearised at its optimum, factorised with qdldl.

At an optimum ``(x, y, s)`` of ``min 1/2 x'Px + q'x  s.t.  Ax + s = b, s in K`` (``y`` the
dual, Clarabel's ``z``), a change of the data moves the point along

    P dx + A' dy = r_x,    A dx + ds = r_y,    ds = -H dy,

the last line the linearised complementarity of each cone. With ``w = y - s``, ``y`` is the
projection of ``w`` onto the (self-dual) cone and ``-s`` that onto its polar, so
``dy = Q dw`` and ``ds = (Q - I) dw`` for ``Q`` the derivative of the projection:
``H = (I - Q) Q^+`` on the range of ``Q``, infinite on its null space (a row or cone
direction that does not bind: ``dy = 0`` there). Zero-cone rows have ``H = 0``; a
nonnegative row binds (``H = 0``) where ``y > s`` and not (``H = inf``) where ``y < s``.

Each cone's rows are turned to the eigenvectors of its ``H`` (``T``, orthogonal), so that
``H`` is diagonal and a direction of infinite ``H`` is taken out exactly (its ``dy = 0``):
a large finite value would leave ``dy = r / H``, and ``r`` is as large as the rows' data
(1e6 for the window of a big pack in absolute kJ). The symmetric quasi-definite
``[[P + d I, A'T], [T'A, -(H + d I)]]`` (``d`` of ``DELTAS``: ``P`` is mostly zero) is factorised
once with qdldl; ``solve`` refines against the unregularised one.
"""

from __future__ import annotations

import numpy as np
import qdldl
import scipy.sparse as sp

from ..assemble import ConicProblem
from ..errors import SolverError

# static regularisation of both diagonal blocks (qdldl needs quasi-definite; at 1e-9 a
# pivot of a hybrid's problem lost its sign to round-off); a larger one if it still fails.
# Refinement and the GMRES of ``sensitivity.py`` work against the unregularised matrix: the
# sensitivities agreed to 1e-14 between 1e-8 and 1e-6.
DELTAS = (1e-7, 1e-5, 1e-3)
BINDS = 1e-7  # an eigenvalue of Q within this of 0 (a direction that does not bind) or of 1
REFINE_STEPS = 3


def factor_quasi_definite(upper: sp.csc_matrix, n: int, what: str) -> qdldl.Solver:
    """qdldl's factor of the symmetric ``upper`` (its upper triangle) regularised by ``+d`` on
    the first ``n`` diagonal entries and ``-d`` on the rest, ``d`` the first of ``DELTAS``
    that factorises; ``what`` names the caller in the error when none does."""
    m = upper.shape[0] - n
    for delta in DELTAS:
        reg = sp.diags(np.concatenate([np.full(n, delta), np.full(m, -delta)]))
        try:
            return qdldl.Solver(sp.csc_matrix(upper + reg), upper=True)
        except RuntimeError:  # "not quasi-definite": a pivot lost its sign to round-off
            pass
    raise SolverError(f"{what}: the KKT system could not be factorised", "qdldl")


def refined_solve(factor: qdldl.Solver, K: sp.spmatrix, r: np.ndarray, steps: int = REFINE_STEPS) -> np.ndarray:
    """``K^-1 r`` from the regularised ``factor``, refined ``steps`` times against ``K`` itself."""
    u = factor.solve(r)
    for _ in range(steps):
        u = u + factor.solve(r - K @ u)
    return u


def soc_projection_derivative(w: np.ndarray) -> np.ndarray:
    """``(k, 3, 3)``: the derivative of the projection onto the 3-d second-order cone at each
    row of ``w`` (``(k, 3)``: ``t, u``)."""
    t, u = w[:, 0], w[:, 1:]
    nu = np.linalg.norm(u, axis=1)
    out = np.zeros((w.shape[0], 3, 3))
    inside = t >= nu  # the projection is the identity
    out[inside] = np.eye(3)
    mid = ~inside & (t > -nu)  # -w outside the cone too: onto the boundary
    if mid.any():
        e = u[mid] / nu[mid, None]
        r = t[mid] / nu[mid]
        out[mid, 0, 0] = 0.5
        out[mid, 0, 1:] = out[mid, 1:, 0] = 0.5 * e
        out[mid, 1:, 1:] = 0.5 * ((1 + r)[:, None, None] * np.eye(2) - r[:, None, None] * e[:, :, None] * e[:, None, :])
    return out


def complementarity(problem: ConicProblem, y: np.ndarray, s: np.ndarray) -> tuple[sp.csc_matrix, np.ndarray]:
    """``(T, h)``: ``H = T diag(h) T'`` at the optimum (``ds = -H dy``), ``T`` orthogonal and
    block diagonal (the identity on zero and nonnegative rows), ``h = inf`` on directions
    that do not bind (module docstring)."""
    nz, nn, m = problem.n_zero, problem.n_nonneg, problem.m
    h = np.zeros(m)
    lin = slice(nz, nz + nn)
    h[lin] = np.where(y[lin] > s[lin], 0.0, np.inf)
    rows, cols, vals = [np.arange(nz + nn)], [np.arange(nz + nn)], [np.ones(nz + nn)]
    if problem.n_soc:
        first = nz + nn
        lam, vec = np.linalg.eigh(soc_projection_derivative((y[first:] - s[first:]).reshape(-1, 3)))
        with np.errstate(divide="ignore"):
            hc = np.where(lam < BINDS, np.inf, np.where(lam > 1.0 - BINDS, 0.0, (1.0 - lam) / lam))
        h[first:] = hc.ravel()
        base = first + 3 * np.arange(problem.n_soc)
        r = np.broadcast_to(base[:, None, None] + np.arange(3)[None, :, None], vec.shape)
        c = np.broadcast_to(base[:, None, None] + np.arange(3)[None, None, :], vec.shape)
        rows.append(r.ravel()), cols.append(c.ravel()), vals.append(vec.ravel())
    T = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(m, m))
    return T, h


class KktSystem:
    """``K = [[P, A'], [A, -H]]`` at an optimum, factorised once (regularised) with qdldl, in
    the rows turned by ``T`` (``K = Tt K' Tt'``, ``Tt = diag(I, T)``)."""

    def __init__(self, problem: ConicProblem, x: np.ndarray, y: np.ndarray):
        self.n, self.m = n, m = problem.n, problem.m
        s = problem.b - problem.A @ x  # the slack (rows left out by screening: not binding)
        T, h = complementarity(problem, np.asarray(y, float), s)
        self.T = sp.block_diag([sp.identity(n), T], format="csr")
        self.free = np.concatenate([np.ones(n, bool), np.isfinite(h)])  # taken-out directions: dy = 0
        keep = sp.diags(np.isfinite(h).astype(float))
        At = (keep @ (T.T @ problem.A)).tocsc()
        # a direction taken out: -1 on its diagonal, nothing else, right-hand side 0
        D = sp.diags(np.where(np.isfinite(h), h, 1.0))
        P = problem.P  # upper triangular
        self.K = sp.bmat([[P + sp.triu(P, 1).T, At.T], [At, -D]], format="csc")
        upper = sp.bmat([[P, At.T], [None, -D]], format="csc")
        self._factor = factor_quasi_definite(upper, n, "sensitivities")

    def _turned_solve(self, r: np.ndarray) -> np.ndarray:
        return refined_solve(self._factor, self.K, np.where(self.free, r, 0.0))

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``K^-1 rhs`` (in the original rows): the regularised factor, refined against ``K``."""
        return self.T @ self._turned_solve(self.T.T @ rhs)

    def precondition(self, rhs: np.ndarray) -> np.ndarray:
        """The regularised factor's solve alone, unrefined: a preconditioner (a Krylov method
        does the refinement; measured on a day's adjoint: the same GMRES steps and figures to
        1e-9 as the refined solve, at a quarter of the factor solves)."""
        return self.T @ self._factor.solve(np.where(self.free, self.T.T @ rhs, 0.0))

    def matvec(self, u: np.ndarray) -> np.ndarray:
        """``K u`` (a taken-out direction: its own component)."""
        return self.T @ (self.K @ (self.T.T @ u))
