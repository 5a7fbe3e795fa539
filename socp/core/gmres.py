"""Right-preconditioned GMRES without restarts, its inner products written out.

``scipy.sparse.linalg.gmres`` orthogonalises with BLAS level-1/2 calls; with OpenBLAS's
threads on a busy machine each of them cost 2.5 ms against 30 us with one thread (measured,
a vector of 12 000), which made the sensitivities of the built-in line at ds 10 m take
1.7-2.6 s instead of 0.4 s. ``einsum`` runs its own loop, in this thread. A handful of
steps suffices where the preconditioner is the factor of the matrix without a low-rank-like
coupling (``sensitivity.py``: 6-10 steps)."""

from __future__ import annotations

import numpy as np


def _dot(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.einsum("i,i->", a, b))


def gmres(apply, precondition, b: np.ndarray, x0: np.ndarray, rtol: float, max_steps: int) -> tuple[np.ndarray, int, bool]:
    """Solve ``apply(x) = b`` from ``x0``, ``precondition`` approximating the inverse (applied
    on the right). Returns ``(x, steps, converged)``: converged when the residual is at most
    ``rtol`` times that of ``b``."""
    target = rtol * np.sqrt(_dot(b, b))
    r = b - apply(x0)
    beta = np.sqrt(_dot(r, r))
    if beta <= target:
        return x0, 0, True
    V = np.zeros((max_steps + 1, b.size))
    H = np.zeros((max_steps + 1, max_steps))
    V[0] = r / beta
    e1 = np.zeros(max_steps + 1)
    e1[0] = beta
    y, steps, converged = np.zeros(0), 0, False
    for k in range(max_steps):
        w = apply(precondition(V[k]))
        for i in range(k + 1):  # modified Gram-Schmidt
            H[i, k] = _dot(V[i], w)
            w -= H[i, k] * V[i]
        H[k + 1, k] = np.sqrt(_dot(w, w))
        steps = k + 1
        y = np.linalg.lstsq(H[:k + 2, :k + 1], e1[:k + 2], rcond=None)[0]
        residual = np.linalg.norm(e1[:k + 2] - H[:k + 2, :k + 1] @ y)  # small: (k + 2) values
        if residual <= target or H[k + 1, k] == 0.0:
            converged = True
            break
        V[k + 1] = w / H[k + 1, k]
    return x0 + precondition(np.einsum("ij,i->j", V[:steps], y)), steps, converged
