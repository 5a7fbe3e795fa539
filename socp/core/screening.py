"""Row screening: the solver sees only the limit rows that are near binding.

Of the ~31 rows per segment, 16 are power, torque, speed and deceleration limits (tangent
power limits at both end nodes, torque limits at both end nodes, ...); on the built-in
line fewer than 1 % of them bind at the optimum. Leaving out the ones far from binding makes every interior-point iteration
cheaper and the solver smaller. It is exact: the reduced problem is a relaxation of the
full one, so a solution that meets every left-out row is a solution of the full problem.
Every solution is therefore checked against all rows of the full problem (kept assembled
and re-linearised with it); a violated row is put back, with the rows near binding, and
the same reference is solved again.
"""

from __future__ import annotations

import numpy as np

from ..assemble import ConicProblem, row_subset

# keep a limit row whose slack is below this fraction of max(|b|, 1) (units of the row)
NEAR_FRACTION = 0.5
# a left-out row is violated when its slack is below -VIOLATION_TOL * max(|b|, 1): the
# order of Clarabel's own feasibility tolerance, far inside the verification's 1e-5
VIOLATION_TOL = 1e-7
# screen only if at most this fraction of the rows stays (a new solver costs its set-up),
# and screen again (e.g. a guess's rows at a real solution) only if this fraction or less stays
WORTH_IT = 0.85
RESCREEN_GAIN = 0.9


class RowScreen:
    """The rows of ``full`` handed to the solver; ``full`` stays the problem of record."""

    def __init__(self, full: ConicProblem):
        if full.screenable is None:
            raise ValueError("this problem marks no rows that may be screened")
        self.full = full
        self.keep: np.ndarray | None = None  # None: every row
        self.problem = full
        self._entries: np.ndarray | None = None
        self.rebuilds = 0  # times the row set grew after a violation

    @property
    def screened(self) -> bool:
        return self.keep is not None

    def refresh(self) -> None:
        """Carry values rewritten in ``full`` (re-linearisation) into the reduced problem."""
        if self.keep is not None:
            self.problem.A.data[:] = self.full.A.data[self._entries]
            self.problem.b[:] = self.full.b[self.keep]

    def carried(self, a_pos: np.ndarray, b_rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Where entries ``a_pos`` of ``full.A.data`` and rows ``b_rows`` of ``full.b`` are in
        the reduced problem (those left out are dropped)."""
        if self.keep is None:
            return a_pos, b_rows
        a_pos, b_rows = a_pos[self._entries[a_pos]], b_rows[self.keep[b_rows]]
        return (np.cumsum(self._entries) - 1)[a_pos], (np.cumsum(self.keep) - 1)[b_rows]

    def use_full(self, full: ConicProblem) -> None:
        """Another full problem with the same pattern (another vehicle): same rows kept."""
        self.full = full
        if self.keep is None:
            self.problem = full
        else:
            self.problem, self._entries = row_subset(full, self.keep)

    def _scaled_slack(self, x: np.ndarray) -> np.ndarray:
        f = self.full
        return (f.b - f.A @ x) / np.maximum(np.abs(f.b), 1.0)

    def screen(self, x: np.ndarray, families: tuple[str, ...] | None = None) -> bool:
        """Leave out the limit rows (of ``families``, default all) far from binding at ``x``,
        starting afresh from the full problem. ``x`` may be a solution of the current
        problem (a solution of the full one then: no new solve needed) or a guess (left-out
        rows are checked on every solution anyway). False if nothing changed, or too few
        rows would go to pay for a new solver."""
        may_go = self.full.screenable.copy()
        if families is not None:
            may_go[:] = False
            for name in families:
                first, count = self.full.rows[name]
                may_go[first:first + count] = True
        keep = ~may_go | (self._scaled_slack(x) < NEAR_FRACTION)
        if keep.sum() > WORTH_IT * keep.size:
            return False
        if self.keep is not None and keep.sum() > RESCREEN_GAIN * self.keep.sum():
            return False  # already screened, and a new solver would save little
        self._use(keep)
        return True

    def put_back(self, x: np.ndarray) -> bool:
        """Put back left-out rows that ``x`` violates, with all rows near binding at ``x``.
        True if any was violated: ``x`` does not solve the full problem, solve again."""
        if self.keep is None:
            return False
        slack = self._scaled_slack(x)
        violated = ~self.keep & (slack < -VIOLATION_TOL)
        if not violated.any():
            return False
        self.rebuilds += 1
        self._use(self.keep | violated | (self.full.screenable & (slack < NEAR_FRACTION)))
        return True

    def _use(self, keep: np.ndarray) -> None:
        self.keep = keep
        self.problem, self._entries = row_subset(self.full, keep)
