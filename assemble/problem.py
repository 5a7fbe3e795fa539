"""The conic problem handed to the solver, in scaled units, and its update map.

Scaled units (docs/method.md, section 4): forces in kN, energies in kJ (kN m), speeds in m/s,
kinetic-energy state ``z = v^2`` in m^2/s^2, times in s, fuel in kJ.
Clarabel form: ``min 1/2 x'Px + q'x  s.t.  Ax + s = b``, ``s`` in zero, nonnegative,
then ``n_soc`` three-dimensional second-order cones, in that row order.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..model.errors import InputError


V_FLOOR_MPS = 1.0  # reference speeds are floored here before a tangent is taken
# ... and here before the tangent of a timetable wait's driving time (``UpdateSpec.wait``):
# a bus that creeps into a stop to shorten its wait there (0.8 m/s on the last 5 m of a
# reproducer) must see the tangent exact at its own speed, else the fixed point over-counts
# the wait; tangents at slower references are steep (ds / v^3), so not lower
WAIT_V_FLOOR_MPS = 0.1


@dataclass
class UpdateSpec:
    """Where the reference-speed dependent values live, and how to recompute them."""

    v_floor: float
    t_node: np.ndarray  # tangent rows: node of the speed state
    t_power: np.ndarray  # |P_limit| in kW
    t_offset: np.ndarray  # constant added to the z coefficient (node-force drag term)
    t_rhs: np.ndarray  # constant added to the right-hand side (node-force road term, kN)
    t_pos_a: np.ndarray  # position in A.data of the z coefficient
    t_pos_b: np.ndarray  # row in b
    l_seg: np.ndarray  # loss cones: segment
    l_coef: np.ndarray  # c such that the F_B coefficient is -2 sqrt(c v): 1e3 R / V^2 (1/(kN m/s))
    l_scale: np.ndarray  # the entry is l_scale * (-2 sqrt(c v)) (F_B eliminated: +-1/ds on E)
    l_pos: np.ndarray  # position in A.data
    f_seg: np.ndarray  # fuel quadratic: segment
    f_coef: np.ndarray  # 2 a2' ds (P holds 2 a2' ds vbar)
    f_pos: np.ndarray  # position in P.data
    signal: "TimeTangentSpec | None" = None  # the earliest-passing rows of signals
    wait: "TimeTangentSpec | None" = None  # the driving time a timetable's waits count (``stops.py``)
    # proximal term rho/2 sum w (z - z_r)^2 (zero, with its gradient, at a fixed point z = z_r):
    # P's z diagonal (in the pattern from the start, 0 while off) and q's z entries
    prox_pos: np.ndarray | None = None  # position in P.data of each z's diagonal entry
    prox_col: np.ndarray | None = None  # column of each z
    prox_weight: np.ndarray | None = None  # w: the node's distance weight over the route length
    prox_rho: float = 0.0  # kJ per (m^2/s^2)^2; 0: off
    # changed_entries(), once asked (a solver, the energy offset and a screened solver each
    # ask; a sizing loop's next vehicle takes it over: ``share_positions``)
    _changed: tuple | None = field(default=None, init=False, repr=False, compare=False)

    def changed_entries(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every value a re-linearisation rewrites: (positions in A.data, rows of b,
        positions in P.data), each sorted and unique."""
        if self._changed is None:
            a, b = self.rewritten()
            self._changed = (np.unique(a), np.unique(b), np.unique(self.f_pos))
        return self._changed

    def rewritten(self) -> tuple[np.ndarray, np.ndarray]:
        """The positions in A.data and the rows of b of :meth:`changed_entries`, unsorted and
        possibly repeated (enough for a mask; no set operations: each assembly asks)."""
        specs = self.time_tangents()
        return (np.concatenate([self.t_pos_a, self.l_pos, *(s.pos_a for s in specs)]),
                np.concatenate([self.t_pos_b, *(s.row for s in specs)]))

    def same_positions(self, other: "UpdateSpec") -> bool:
        """The same re-linearised entries and rows as ``other`` (its problem's pattern)."""
        fields = ("t_pos_a", "l_pos", "t_pos_b", "f_pos")
        if not all(np.array_equal(getattr(self, f), getattr(other, f)) for f in fields):
            return False
        for sa, sb in ((self.signal, other.signal), (self.wait, other.wait)):
            if sa is None or sb is None:
                if sa is not sb:
                    return False
            elif not (np.array_equal(sa.pos_a, sb.pos_a) and np.array_equal(sa.row, sb.row)):
                return False
        return True

    def share_positions(self, other: "UpdateSpec") -> bool:
        """Take over ``other``'s ``changed_entries()`` where the positions are the same
        (another vehicle on the same grid); True if they are."""
        if other._changed is None or not self.same_positions(other):
            return False
        self._changed = other._changed
        return True

    def time_tangents(self) -> list["TimeTangentSpec"]:
        """The rows with driving times bounded below by tangents: the signals', the waits'."""
        return [spec for spec in (self.signal, self.wait) if spec is not None]


@dataclass
class TimeTangentSpec:
    """Rows holding a sum of exact segment times bounded below by tangents (both valid at
    any reference, exact at it): speed ``sqrt(z) <= (z + v_r^2) / (2 v_r)`` and
    ``2 ds / u >= 2 ds (2 / u_r - u / u_r^2)`` for ``u`` the sum of the segment's two node
    speeds, so the time is at least ``3 ds / u_r - sum_j ds / (u_r^2 v_j) z_j``. The signals'
    ``time to the signal >= a - D`` (pass no earlier than the green start) and the waits'
    driving time (``scp_problem.wait_rows``). Per row: its b row and constant; per (row,
    segment) pair: the segment and the entry of each end node's z (-1 at a stop)."""

    row: np.ndarray  # (n_rows,) row in b
    rhs: np.ndarray  # (n_rows,) constant part of b: -(a - D)
    pair_row: np.ndarray  # (n_pairs,) index into ``row``
    pair_seg: np.ndarray  # (n_pairs,) segment
    pair_ds: np.ndarray  # (n_pairs,) its length
    pair_entry: np.ndarray  # (n_pairs, 2) entry of z at the segment's start and end node, -1 at a stop
    entry_node: np.ndarray  # (n_entries,) node of each entry
    pos_a: np.ndarray  # (n_entries,) position in A.data
    moving: np.ndarray  # (n_nodes,) 1.0 where the node carries z, 0.0 at stops
    v_floor: float = V_FLOOR_MPS  # reference speeds are floored here


@dataclass
class ConicProblem:
    P: sp.csc_matrix  # upper triangular
    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    n_zero: int
    n_nonneg: int
    n_soc: int  # number of 3-dimensional second-order cones
    layout: object  # where each variable and row family lives (assemble.layout)
    constant_kj: float  # objective terms that do not depend on x (kJ)
    update: UpdateSpec | None = None
    screenable: np.ndarray | None = None  # bool per row: a limit row that may be left out (screening)
    # where each assembled triplet landed in A.data (``csc.Triplets.build``), so that a problem
    # of the same pattern (another vehicle: ``build_scp_problem(like=...)``) skips the sort
    entry_position: np.ndarray | None = None

    @property
    def n(self) -> int:
        return self.A.shape[1]

    @property
    def m(self) -> int:
        return self.A.shape[0]


def diagonal_p(n: int, cols: np.ndarray, vals: np.ndarray) -> tuple[sp.csc_matrix, np.ndarray]:
    """Diagonal P (trivially upper triangular) on ``cols``; returns it and the data position of each."""
    order = np.argsort(cols)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.add.at(indptr, cols + 1, 1)
    indptr = np.cumsum(indptr)
    P = sp.csc_matrix((np.asarray(vals, float)[order], cols[order].astype(np.int64), indptr), shape=(n, n))
    pos = np.empty(cols.size, dtype=np.int64)
    pos[order] = np.arange(cols.size)
    return P, pos


def row_subset(problem: ConicProblem, keep: np.ndarray) -> tuple[ConicProblem, np.ndarray]:
    """The same problem with only the rows where ``keep`` is True (zero-cone and cone rows
    must be kept: only nonnegative rows may go). Columns are unchanged.

    Returns ``(sub, entries)``: ``sub.A.data`` is ``problem.A.data[entries]`` and ``sub.b``
    is ``problem.b[keep]``, so values rewritten in ``problem`` are carried over by a gather.
    ``sub`` shares ``P`` and ``q`` with ``problem``."""
    keep = np.asarray(keep, dtype=bool)
    nz, nn = problem.n_zero, problem.n_nonneg
    if keep.shape != (problem.m,) or not (keep[:nz].all() and keep[nz + nn:].all()):
        raise InputError("row_subset keeps every zero-cone and second-order-cone row")
    A = problem.A
    new_row = np.cumsum(keep) - 1
    entries = keep[A.indices]
    counts = np.concatenate(([0], np.cumsum(entries)))
    sub_A = sp.csc_matrix((A.data[entries], new_row[A.indices[entries]].astype(np.int64),
                           counts[A.indptr].astype(np.int64)), shape=(int(keep.sum()), A.shape[1]))
    # the columns are unchanged; the layout's row families stay those of ``problem``
    sub = ConicProblem(P=problem.P, q=problem.q, A=sub_A, b=problem.b[keep], n_zero=nz,
                       n_nonneg=int(keep[nz:nz + nn].sum()), n_soc=problem.n_soc, layout=problem.layout,
                       constant_kj=problem.constant_kj)
    return sub, entries
