"""Row screening: a solver that shows Clarabel only the limit rows near binding.

Of the ~31 rows per segment, 16 are power, torque, speed and deceleration limits (tangent
power limits at both end nodes, torque limits at both end nodes, ...); on the built-in
line fewer than 1 % of them bind at the optimum. Leaving out the ones far from binding
makes every interior-point iteration cheaper and the solver smaller. It is exact: the
reduced problem is a relaxation of the full one, so a solution that meets every left-out
row is a solution of the full problem. Every solution is therefore checked against all
rows of the full problem (kept assembled and re-linearised with it); a violated row is put
back, with the rows near binding, and the same reference is solved again.

``ScreenedSolver`` has the face of ``conic.ConicSolver``: the SCP loop does not know
whether rows are left out.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import scipy.sparse as sp

from ..assemble import ConicProblem, row_subset
from ..errors import InputError, PatternError
from .conic import ConicSolution, ConicSolver, same_structure

# keep a limit row whose slack is below this fraction of max(|b|, 1) (units of the row)
NEAR_FRACTION = 0.5
# a left-out row is violated when its slack is below -VIOLATION_TOL * max(|b|, 1): the
# order of Clarabel's own feasibility tolerance, far inside the verification's 1e-5
VIOLATION_TOL = 1e-7
# screen only if at most this fraction of the rows stays (a new solver costs its set-up),
# and screen again (e.g. a guess's rows at a real solution) only if this fraction or less stays
WORTH_IT = 0.85
RESCREEN_GAIN = 0.9


class ScreenedSolver:
    """A Clarabel solver for a subset of the rows of ``problem`` (the problem of record,
    which the caller keeps re-linearising in place). With ``guess``, a point expected near
    the optimum (e.g. a coarser grid's speeds and forces), the first solve is already
    screened there, but not in the deceleration rows: a coarse grid says little about the
    braking of single fine segments."""

    def __init__(self, problem: ConicProblem, guess: np.ndarray | None = None, **settings):
        if problem.screenable is None:
            raise InputError("this problem marks no rows that may be screened")
        self.problem = problem
        self.keep: np.ndarray | None = None  # None: every row
        self.reduced = problem
        self._entries: np.ndarray | None = None
        self.rebuilds = 0  # times the row set grew after a violation
        self.relaxed = 0  # rows the last solution violates, kept as a steering step (``solve``)
        self.solved_rows = self.rows  # rows of the problem the last solution solves
        self._settled = False  # screened at an SCP solution (kept by later runs and vehicles)
        self._overhead_s = 0.0
        if guess is not None:
            self._screen(guess, problem.layout.screenable(deceleration=False))
        self._inner = ConicSolver(self.reduced, **settings)
        self._setup_s = self._inner.take_setup_s()
        self._changed = self._carried(problem.update.changed_entries())  # in the reduced problem

    # -- the solver face
    @property
    def rows(self) -> int:
        return self.reduced.m

    @property
    def screened(self) -> bool:
        return self.keep is not None

    @property
    def retries(self) -> int:
        return self._inner.retries

    def set_settings(self, settings: dict) -> None:
        self._inner.set_settings(settings)

    def take_setup_s(self) -> float:
        out, self._setup_s = self._setup_s, 0.0
        return out

    def take_overhead_s(self) -> float:
        """Time spent changing the row set (new solvers) since the last call."""
        out, self._overhead_s = self._overhead_s, 0.0
        return out

    def push(self) -> None:
        """Carry the values re-linearised in the full problem into the reduced one, and
        push those that Clarabel sees."""
        if self.keep is not None:
            self.reduced.A.data[:] = self.problem.A.data[self._entries]
            self.reduced.b[:] = self.problem.b[self.keep]
        self._inner.push(self._changed)

    def replace(self, problem: ConicProblem) -> None:
        """Another full problem with the same pattern (another vehicle): the same rows kept
        (left-out rows that bind for it are put back by the next solve's check). The
        reduced problem keeps its pattern and takes the new values by the gather; raises
        PatternError if the full pattern differs."""
        if not same_structure(problem, self.problem):
            raise PatternError("the new problem's sparsity pattern differs; build a new solver")
        before = self.problem.update
        self.problem = problem
        if self.keep is None:
            self.reduced = problem
        else:
            red = self.reduced
            A = sp.csc_matrix((problem.A.data[self._entries], red.A.indices, red.A.indptr), shape=red.A.shape)
            self.reduced = dataclasses.replace(red, P=problem.P, q=problem.q, A=A, b=problem.b[self.keep],
                                               layout=problem.layout, constant_kj=problem.constant_kj)
        self._inner.replace(self.reduced, same_pattern=True)
        if not problem.update.same_positions(before):  # else the re-linearised entries are where they were
            self._changed = self._carried(problem.update.changed_entries())

    def solve(self, steers=None) -> ConicSolution:
        """Solve the reduced problem; while its solution violates a left-out row, put the
        row back and solve again (the returned solution counts every solve).
        ``steers(x)``: True where solution ``x`` can only steer the SCP (eq. (25) cannot
        hold at it): a violated row is then put back for the next solve, this one is not
        repeated, and ``relaxed`` (the rows it violates) says so."""
        self.relaxed = 0
        sol = self._inner.solve()
        keep = self.keep  # the rows of the problem ``sol`` solves
        self.solved_rows = self.rows
        while sol.solved:
            start = time.perf_counter()
            before = self.keep
            violated = self._put_back(sol.x)
            if violated:
                self._rebuild()
            self._overhead_s += time.perf_counter() - start
            if not violated:
                break
            if steers is not None and steers(sol.x):
                self.relaxed = int(np.sum(~before & self.keep & (self._scaled_slack(sol.x) < -VIOLATION_TOL)))
                break
            again = self._inner.solve()
            again.ipm_iterations += sol.ipm_iterations
            again.solve_time_s += sol.solve_time_s
            sol, keep = again, self.keep
            self.solved_rows = self.rows
        if keep is not None and sol.z is not None:  # duals of the full problem: 0 on rows left out
            z = np.zeros(self.problem.m)
            z[keep] = sol.z
            sol.z = z
        return sol

    def settle(self, x: np.ndarray) -> None:
        """At the first SCP solution: from now on only the limit rows near binding there."""
        if self._settled:
            return
        self._settled = True
        start = time.perf_counter()
        if self._screen(x, self.problem.screenable):
            self._rebuild()
        self._overhead_s += time.perf_counter() - start

    # -- row sets
    def _carried(self, changed: tuple) -> tuple:
        """Where entries of the full problem's A.data and rows of its b are in the reduced
        problem (those left out are dropped)."""
        a_pos, b_rows, p_pos = changed
        if self.keep is None:
            return changed
        a_pos, b_rows = a_pos[self._entries[a_pos]], b_rows[self.keep[b_rows]]
        return (np.cumsum(self._entries) - 1)[a_pos], (np.cumsum(self.keep) - 1)[b_rows], p_pos

    def _scaled_slack(self, x: np.ndarray) -> np.ndarray:
        f = self.problem
        return (f.b - f.A @ x) / np.maximum(np.abs(f.b), 1.0)

    def _screen(self, x: np.ndarray, may_go: np.ndarray) -> bool:
        """Leave out the rows of ``may_go`` far from binding at ``x``, starting afresh from
        the full problem. False if nothing changed, or too few rows would go to pay for a
        new solver."""
        keep = ~may_go | (self._scaled_slack(x) < NEAR_FRACTION)
        if keep.sum() > WORTH_IT * keep.size:
            return False
        if self.keep is not None and keep.sum() > RESCREEN_GAIN * self.keep.sum():
            return False  # already screened, and a new solver would save little
        self._use(keep)
        return True

    def _put_back(self, x: np.ndarray) -> bool:
        """Put back left-out rows that ``x`` violates, with all rows near binding at ``x``.
        True if any was violated: ``x`` does not solve the full problem, solve again."""
        if self.keep is None:
            return False
        slack = self._scaled_slack(x)
        violated = ~self.keep & (slack < -VIOLATION_TOL)
        if not violated.any():
            return False
        self.rebuilds += 1
        self._use(self.keep | violated | (self.problem.screenable & (slack < NEAR_FRACTION)))
        return True

    def _use(self, keep: np.ndarray) -> None:
        self.keep = keep
        self.reduced, self._entries = row_subset(self.problem, keep)

    def _rebuild(self) -> None:
        """A Clarabel solver for the new row set, in the current settings."""
        user, settings, retries = self._inner.user_settings, self._inner.settings, self._inner.retries
        self._inner = None  # free the old KKT system before the new one is built (no reference left)
        inner = ConicSolver(self.reduced, **user)
        inner.set_settings(settings)
        inner.retries = retries
        self._changed = self._carried(self.problem.update.changed_entries())
        self._setup_s += inner.take_setup_s()
        self._inner = inner
