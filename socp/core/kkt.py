"""The KKT system of a solved conic problem, linearised at its optimum, factorised with qdldl.

At an optimum ``(x, y, s)`` of ``min 1/2 x'Px + q'x  s.t.  Ax + s = b, s in K`` (``y`` the
dual, Clarabel's ``z``), a change of the data moves the point along

    P dx + A' dy = r_x,    A dx + ds = r_y,    ds = -H dy,

the last line the linearised complementarity of each cone. With ``w = y - s``, ``y`` is the
projection of ``w`` onto the (self-dual) cone and ``-s`` that onto its polar, so
``dy = Q dw`` and ``ds = (Q - I) dw`` for ``Q`` the derivative of the projection:
``H = (I - Q) Q^+`` on the range of ``Q``, infinite on its null space (a row or cone
direction that does not bind: ``dy = 0`` there). Zero-cone rows have ``H = 0``; a
nonnegative row binds (``H = 0``) where ``y > s`` and not (``H = inf``) where ``y < s``. The
infinite values are ``H_MAX``, so that such a row's ``dy`` is ``r / H_MAX``, negligible.

The symmetric quasi-definite matrix ``[[P + d I, A'], [A, -(H + d I)]]`` (``d = DELTA``:
``P`` is mostly zero) is factorised once with qdldl; ``solve`` refines against the
unregularised one.
"""

from __future__ import annotations

import numpy as np
import qdldl
import scipy.sparse as sp

from ..assemble import ConicProblem

DELTA = 1e-9  # static regularisation of both diagonal blocks (qdldl needs quasi-definite)
H_MAX = 1e7  # the linearised complementarity of a row or cone direction that does not bind
REFINE_STEPS = 3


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


def complementarity(problem: ConicProblem, y: np.ndarray, s: np.ndarray) -> sp.csc_matrix:
    """``H`` (``m x m``, block diagonal) at the optimum: ``ds = -H dy`` (module docstring)."""
    nz, nn, m = problem.n_zero, problem.n_nonneg, problem.m
    diag = np.zeros(m)
    lin = slice(nz, nz + nn)
    diag[lin] = np.where(y[lin] > s[lin], 0.0, H_MAX)
    rows, cols, vals = [np.arange(nz + nn)], [np.arange(nz + nn)], [diag[:nz + nn]]
    if problem.n_soc:
        first = nz + nn
        w = (y[first:] - s[first:]).reshape(-1, 3)
        lam, vec = np.linalg.eigh(soc_projection_derivative(w))
        h = np.where(lam > 1.0 / (1.0 + H_MAX), (1.0 - lam) / np.maximum(lam, 1e-300), H_MAX)
        h = np.clip(h, 0.0, H_MAX)
        blocks = np.einsum("kij,kj,klj->kil", vec, h, vec)
        base = first + 3 * np.arange(problem.n_soc)
        r = (base[:, None, None] + np.arange(3)[None, :, None]).repeat(3, axis=2)
        c = (base[:, None, None] + np.arange(3)[None, None, :]).repeat(3, axis=1)
        rows.append(r.ravel()), cols.append(c.ravel()), vals.append(blocks.ravel())
    return sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(m, m))


class KktSystem:
    """``K = [[P, A'], [A, -H]]`` at an optimum, factorised once (regularised) with qdldl."""

    def __init__(self, problem: ConicProblem, x: np.ndarray, y: np.ndarray):
        self.n, self.m = problem.n, problem.m
        s = problem.b - problem.A @ x  # the slack (rows left out by screening: not binding)
        H = complementarity(problem, np.asarray(y, float), s)
        P = problem.P  # upper triangular
        P_sym = P + sp.triu(P, 1).T
        self.K = sp.bmat([[P_sym, problem.A.T], [problem.A, -H]], format="csc")
        reg = np.concatenate([np.full(self.n, DELTA), np.full(self.m, -DELTA)])
        upper = sp.bmat([[P, problem.A.T], [None, -sp.triu(H)]], format="csc") + sp.diags(reg, format="csc")
        self._factor = qdldl.Solver(sp.csc_matrix(upper), upper=True)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``K^-1 rhs``: the regularised factor, refined against ``K``."""
        u = self._factor.solve(rhs)
        for _ in range(REFINE_STEPS):
            u = u + self._factor.solve(rhs - self.K @ u)
        return u
