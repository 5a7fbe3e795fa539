"""Conic problems as CBF files (CBLIB's Conic Benchmark Format, version 3), and back.

A problem in Clarabel's form (``assemble.problem``),

    min 1/2 x'Px + q'x + c   s.t.   Ax + s = b,  s in K  (zero, nonnegative, second-order cones),

is written in CBF's form, ``min g'y + g0  s.t.  F y + h in K_i`` with every variable free:

- variables ``y = (x, t)``: ``F`` (free), ``t`` the epigraph of the quadratic term;
- rows ``-A x + b`` in ``L=`` (zero cone), ``L+`` (nonnegative), one ``Q 3`` per
  second-order cone, in Clarabel's row order;
- the quadratic term through rotated cones ``QR``: for a diagonal ``P`` (every problem
  socp assembles) one epigraph variable ``t_i`` per nonzero ``d_i``, ``(t_i, 1, sqrt(d_i) x_i)``
  in ``QR``, i.e. ``2 t_i >= d_i x_i^2``; otherwise one, ``(t, 1, R x)`` with ``R'R = P``;
  the objective is ``q'x + sum t``;
- the constant ``c`` as ``OBJBCOORD``.

The values are written in Python's round-trip repr, so a file read back holds exactly the
problem written. Units are the problem's own (the assembly's scaled units: kN, kJ, m/s,
m^2/s^2, s; the objective in kJ).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ..model import InputError
from .atomic import write_text

CBF_VERSION = 3
# a dense factor of a non-diagonal P is taken on at most this many of its columns
MAX_DENSE_P = 3000


@dataclass
class CbfProblem:
    """What a CBF file of free variables holds: ``min c'y + c0  s.t.  A y + b in cones``,
    ``cones`` the constraint cones in row order as ``(kind, dimension)``, kind one of
    ``"L="``, ``"L+"``, ``"Q"``, ``"QR"``."""

    c: np.ndarray  # (n,)
    c0: float
    A: sp.csc_matrix  # (m, n)
    b: np.ndarray  # (m,)
    cones: list[tuple[str, int]] = field(default_factory=list)
    comment: str = ""

    @property
    def n(self) -> int:
        return self.A.shape[1]

    @property
    def m(self) -> int:
        return self.A.shape[0]

    @property
    def nnz(self) -> int:
        return int(self.A.nnz)


def _p_factor(P: sp.spmatrix) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``R`` with ``R'R = P`` (``P`` upper triangular or symmetric, positive semidefinite)
    as triplets (row of R, column, value); a diagonal ``P`` (every problem socp assembles)
    gives one row per nonzero, others a dense eigen-factor on their nonzero columns."""
    P = sp.coo_matrix(P)
    keep = P.data != 0
    r, c, v = P.row[keep], P.col[keep], P.data[keep]
    if np.all(r == c):
        if np.any(v < 0):
            raise InputError("P has a negative diagonal entry: the quadratic objective is not convex")
        order = np.argsort(c)
        return np.arange(c.size), c[order], np.sqrt(v[order])
    cols = np.unique(np.concatenate([r, c]))
    if cols.size > MAX_DENSE_P:
        raise InputError(f"a non-diagonal P on {cols.size} columns: more than {MAX_DENSE_P} to factor densely")
    where = {int(j): k for k, j in enumerate(cols)}
    dense = np.zeros((cols.size, cols.size))
    for i, j, x in zip(r, c, v):
        dense[where[int(i)], where[int(j)]] = x
    dense = np.triu(dense) + np.triu(dense, 1).T if np.allclose(np.tril(dense, -1), 0) else 0.5 * (dense + dense.T)
    w, V = np.linalg.eigh(dense)
    if w.min() < -1e-9 * max(1.0, w.max()):
        raise InputError("P is not positive semidefinite: the quadratic objective is not convex")
    R = np.sqrt(np.clip(w, 0, None))[:, None] * V.T
    R = R[w > 1e-15 * max(1.0, w.max())]
    rr, cc = np.nonzero(R)
    return rr, cols[cc], R[rr, cc]


def from_clarabel(P: sp.spmatrix, q: np.ndarray, A: sp.spmatrix, b: np.ndarray, n_zero: int, n_nonneg: int,
                  soc_dims: list[int] | int, constant: float = 0.0, comment: str = "") -> CbfProblem:
    """The CBF form of ``min 1/2 x'Px + q'x + constant, Ax + s = b``, ``s`` in the zero
    cone (``n_zero`` rows), the nonnegative cone (``n_nonneg``), then second-order cones of
    dimensions ``soc_dims`` (an int: that many cones of dimension 3)."""
    A = sp.csc_matrix(A)
    m, n = A.shape
    q, b = np.asarray(q, float), np.asarray(b, float)
    socs = [3] * soc_dims if isinstance(soc_dims, int) else list(soc_dims)
    if n_zero + n_nonneg + sum(socs) != m or q.shape != (n,) or b.shape != (m,):
        raise InputError(f"cones of {n_zero + n_nonneg + sum(socs)} rows, q of {q.size} and b of {b.size} "
                         f"do not fit A of shape {A.shape}")
    cones = [(kind, k) for kind, k in (("L=", n_zero), ("L+", n_nonneg)) if k] + [("Q", k) for k in socs]
    rr, rc, rv = _p_factor(P)
    coo = A.tocoo()
    keep = coo.data != 0
    rows, cols, vals = [coo.row[keep]], [coo.col[keep]], [-coo.data[keep]]
    h, c = [b], [q]
    if rv.size and np.all(np.bincount(rr) == 1) and np.unique(rc).size == rc.size:
        # a diagonal P: one epigraph per term, (t_i, 1, sqrt(d_i) x_i) in QR, 2 t_i >= d_i x_i^2.
        # Measured on the exact re-drive of dp_line: Clarabel solves this form in 17
        # iterations; one cone (t, 1, R x) for the whole sum ended AlmostSolved after 32
        k = rv.size
        first = m + 3 * np.arange(k)
        rows += [first, first + 2]
        cols += [n + np.arange(k), rc]
        vals += [np.ones(k), rv]
        h.append(np.tile([0.0, 1.0, 0.0], k))
        c.append(np.ones(k))
        cones += [("QR", 3)] * k
        m, n = m + 3 * k, n + k
    elif rv.size:  # (t, 1, R x) in QR: 2 t >= |R x|^2 = x'Px
        k = int(rr.max()) + 1
        rows += [np.array([m]), m + 2 + rr]
        cols += [np.array([n]), rc]
        vals += [np.array([1.0]), rv]
        h.append(np.concatenate([[0.0, 1.0], np.zeros(k)]))
        c.append(np.ones(1))
        cones.append(("QR", 2 + k))
        m, n = m + 2 + k, n + 1
    h, c = np.concatenate(h), np.concatenate(c)
    F = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(m, n))
    return CbfProblem(c=c, c0=float(constant), A=F, b=h, cones=cones, comment=comment)


def cbf_text(problem: CbfProblem) -> str:
    """The problem as the text of a CBF file (version 3)."""
    r = repr
    # VER first (the format's rule), then the comment lines
    lines = [f"VER\n{CBF_VERSION}\n"] + [f"# {line}" for line in problem.comment.splitlines()]
    lines += ["OBJSENSE\nMIN\n", f"VAR\n{problem.n} 1\nF {problem.n}\n",
              f"CON\n{problem.m} {len(problem.cones)}"]
    lines += [f"{kind} {k}" for kind, k in problem.cones]
    nz = np.flatnonzero(problem.c)
    lines += ["", f"OBJACOORD\n{nz.size}"] + [f"{j} {r(float(problem.c[j]))}" for j in nz]
    if problem.c0:
        lines += ["", f"OBJBCOORD\n{r(float(problem.c0))}"]
    coo = problem.A.tocoo()
    order = np.lexsort((coo.row, coo.col))
    lines += ["", f"ACOORD\n{coo.nnz}"]
    lines += [f"{i} {j} {r(float(v))}" for i, j, v in zip(coo.row[order], coo.col[order], coo.data[order])]
    nz = np.flatnonzero(problem.b)
    lines += ["", f"BCOORD\n{nz.size}"] + [f"{i} {r(float(problem.b[i]))}" for i in nz]
    return "\n".join(lines) + "\n"


def write_cbf(path: str | Path, problem: CbfProblem) -> Path:
    """Write ``problem`` as a CBF file (atomically); returns the path."""
    path = Path(path)
    write_text(path, cbf_text(problem))
    return path


def read_cbf(path: str | Path) -> CbfProblem:
    """A CBF file of free scalar variables and ``L=``, ``L+``, ``L-``, ``Q``, ``QR``
    constraint cones (what :func:`write_cbf` writes, and many CBLIB instances), always as a
    minimisation (``MAX`` as the minimum of the negated objective); an ``L-`` block is read
    as ``L+`` of the negated rows. Raises ValueError for what it does not take
    (integer or PSD variables, variable cones other than ``F``, other cones)."""
    tokens: list[list[str]] = [line.split() for line in Path(path).read_text().splitlines()
                               if line.strip() and not line.startswith("#")]
    pos = 0

    def take() -> list[str]:
        nonlocal pos
        pos += 1
        return tokens[pos - 1]

    n = m = 0
    cones: list[tuple[str, int]] = []
    c0, sense = 0.0, "MIN"
    c = b = None
    a_ijv = (np.zeros(0, int), np.zeros(0, int), np.zeros(0))
    while pos < len(tokens):
        key = take()[0]
        if key == "VER":
            if int(take()[0]) > 3:
                raise InputError(f"{path}: CBF version above 3")
        elif key == "OBJSENSE":
            sense = take()[0]
        elif key == "VAR":
            n, k = map(int, take())
            for _ in range(k):
                kind, dim = take()
                if kind != "F":
                    raise InputError(f"{path}: variable cone {kind} (only free variables are read)")
        elif key == "CON":
            m, k = map(int, take())
            cones = [(kind, int(dim)) for kind, dim in (take() for _ in range(k))]
        elif key in ("OBJACOORD", "BCOORD"):
            vec = np.zeros(n if key == "OBJACOORD" else m)
            for _ in range(int(take()[0])):
                i, v = take()
                vec[int(i)] += float(v)
            c, b = (vec, b) if key == "OBJACOORD" else (c, vec)
        elif key == "OBJBCOORD":
            c0 = float(take()[0])
        elif key == "ACOORD":
            rows = [take() for _ in range(int(take()[0]))]
            arr = np.array(rows, dtype=float).reshape(-1, 3)
            a_ijv = (arr[:, 0].astype(int), arr[:, 1].astype(int), arr[:, 2])
        else:
            raise InputError(f"{path}: CBF keyword {key} is not read here")
    A = sp.csc_matrix((a_ijv[2], (a_ijv[0], a_ijv[1])), shape=(m, n))
    c = np.zeros(n) if c is None else c
    b = np.zeros(m) if b is None else b
    if sense == "MAX":
        c, c0 = -c, -c0
    start, out = 0, []
    flip = np.ones(m)
    for kind, dim in cones:
        if kind == "L-":
            flip[start:start + dim] = -1.0
            kind = "L+"
        if kind not in ("L=", "L+", "Q", "QR"):
            raise InputError(f"{path}: constraint cone {kind} is not read here")
        out.append((kind, dim))
        start += dim
    if start != m:
        raise InputError(f"{path}: the cones hold {start} rows, CON says {m}")
    A = sp.diags(flip) @ A
    return CbfProblem(c=c, c0=c0, A=sp.csc_matrix(A), b=flip * b, cones=out)


def to_clarabel(problem: CbfProblem) -> tuple:
    """``(P, q, A, b, cones, constant)`` for Clarabel (``min 1/2 x'Px + q'x``, ``Ax + s = b``):
    ``s = A y + b`` in K is ``(-A) y + s = b``; a rotated cone ``(u, v, w)`` is the
    second-order cone ``((u + v)/sqrt 2, (u - v)/sqrt 2, w)``, a linear map ``T`` of its
    rows. ``cones`` is a list of ``("zero" | "nonneg" | "soc", dimension)``."""
    diag = np.ones(problem.m)
    extra_r, extra_c, extra_v = [], [], []
    start, cones = 0, []
    names = {"L=": "zero", "L+": "nonneg", "Q": "soc", "QR": "soc"}
    h = 1 / np.sqrt(2)
    for kind, dim in problem.cones:
        if kind == "QR":  # rows u, v -> (u + v) h, (u - v) h
            diag[start], diag[start + 1] = h, -h
            extra_r += [start, start + 1]
            extra_c += [start + 1, start]
            extra_v += [h, h]
        cones.append((names[kind], dim))
        start += dim
    T = sp.diags(diag, format="csc") + sp.csc_matrix((extra_v, (extra_r, extra_c)), shape=(problem.m, problem.m))
    A = sp.csc_matrix(-(T @ problem.A))
    b = T @ problem.b
    P = sp.csc_matrix((problem.n, problem.n))
    return P, problem.c.copy(), A, b, cones, problem.c0


__all__ = ["CBF_VERSION", "CbfProblem", "cbf_text", "from_clarabel", "read_cbf", "to_clarabel", "write_cbf"]
