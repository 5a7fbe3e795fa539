"""Clarabel's low-level API: one persistent solver per problem structure, updated in place.

``ConicSolver`` and the screened solver of ``screening.py`` have one face, so the SCP loop
talks to either the same way: ``push()`` the re-linearised entries, ``solve()``,
``set_settings()``, ``replace()`` the problem (same pattern), ``settle()`` at a solution."""

from __future__ import annotations

import signal
import threading
import time
from contextlib import contextmanager, nullcontext
from dataclasses import dataclass

import clarabel
import numpy as np

from ..assemble import ConicProblem
from ..errors import InputError, PatternError


# Settings that keep in-place data updates possible (presolve would drop rows).
BASE_SETTINGS = {"verbose": False, "presolve_enable": False, "input_sparse_dropzeros": False}
# Iterative refinement off: measured ~2x faster per solve on these problems, whose cones
# never sit at their apex (stops are eliminated). Equilibration off: the assembly already
# scales the problem (kN, kJ, m/s); Clarabel's equilibration then costs interior-point
# iterations, more so on fine grids (measured at ds = 1 m on the built-in line: 77 -> 37
# iterations, 15.1 s -> 7.2 s per solve). A failure is retried with Clarabel's defaults.
FAST_SETTINGS = {"iterative_refinement_enable": False, "equilibrate_enable": False}
# Settings Clarabel only takes when a solver is built (an update must not change them).
IMMUTABLE_SETTINGS = ("equilibrate_enable", "presolve_enable", "direct_solve_method", "max_threads")
# Clarabel's statuses, mapped once (a failed solve is retried once, with Clarabel's own
# defaults: iterative refinement and equilibration on, 1e-8).
Status = clarabel.SolverStatus
SOLVED = frozenset({Status.Solved, Status.AlmostSolved})
INFEASIBLE = frozenset({Status.PrimalInfeasible, Status.AlmostPrimalInfeasible})
RETRY = frozenset({Status.NumericalError, Status.MaxIterations, Status.InsufficientProgress,
                   Status.AlmostSolved, Status.MaxTime})


class _Interruptible:
    """Ctrl+C during Clarabel's solve. The solve runs in Rust without the GIL and checks no
    signal: Python's SIGINT handler would run only once the whole solve is done (minutes on
    a fine grid under load). Around each solve in the main thread, a handler that only
    records the signal stands in for a Python one (Python's or the CLI's), and Clarabel's
    termination callback, called at every interior-point iteration, stops the solve once it
    has; the stood-in handler then runs, out of Rust (a KeyboardInterrupt raised in the
    callback would be printed and dropped by the bindings, and the solve carried on). A
    handler that is not Python's (ignored in pool workers, the default action) is left as is."""

    def __init__(self, solver):
        self.solver = solver
        self.caught = None
        self.previous = None

    def _record(self, signum, frame):
        self.caught = signum

    def _stop(self, info) -> bool:
        return self.caught is not None

    def __enter__(self):
        # a Clarabel without termination callbacks (the bindings before they had one) keeps
        # the old behaviour: the interrupt is raised when the solve returns
        if (threading.current_thread() is threading.main_thread() and callable(signal.getsignal(signal.SIGINT))
                and hasattr(self.solver, "set_termination_callback")):
            self.previous = signal.signal(signal.SIGINT, self._record)
            self.solver.set_termination_callback(self._stop)
        return self

    def __exit__(self, *exc) -> None:
        if self.previous is None:
            return
        signal.signal(signal.SIGINT, self.previous)
        self.solver.unset_termination_callback()
        if self.caught is not None:
            self.previous(self.caught, None)  # Python's handler raises KeyboardInterrupt


def _solve(solver):
    """``solver.solve()`` (a ``clarabel.DefaultSolver``), Ctrl+C stopping it (``_Interruptible``)."""
    with _Interruptible(solver):
        return solver.solve()


def same_structure(a: ConicProblem, b: ConicProblem) -> bool:
    """The same cones and the same sparsity pattern of ``P`` and ``A``."""
    return (a.n_zero, a.n_nonneg, a.n_soc) == (b.n_zero, b.n_nonneg, b.n_soc) and all(
        getattr(a, m).shape == getattr(b, m).shape
        and np.array_equal(getattr(a, m).indptr, getattr(b, m).indptr)
        and np.array_equal(getattr(a, m).indices, getattr(b, m).indices) for m in ("P", "A"))


def make_settings(**overrides) -> clarabel.DefaultSettings:
    settings = clarabel.DefaultSettings()
    for key, value in {**BASE_SETTINGS, **overrides}.items():
        if not hasattr(settings, key):
            raise InputError(f"unknown Clarabel setting '{key}'")
        setattr(settings, key, value)
    return settings


# Where the route has chargers, the battery energy columns reach Clarabel in units of this
# many kJ. The day's chargers make the split between charging and the battery's end charge
# hinge on a few per cent of energies of 1e5 kJ: in kJ columns Clarabel stopped "Solved" at a
# 0.6 % worse objective, the end charge 30 kWh above the floor (8 trips of the built-in line,
# a 94.5 kWh pack; an offset of E and scaled window rows still 2.6 % off), while in columns of
# 10 to 1000 kJ it lands on one optimum to 1e-7 in fewer iterations (55 against 66).
CHARGER_E_UNIT_KJ = 100.0


def column_scale(problem: ConicProblem) -> np.ndarray | None:
    """The unit of each column as Clarabel sees it (x = scale * x_clarabel), or None for
    the problem's own: the battery energy's columns in ``CHARGER_E_UNIT_KJ`` where the
    route's chargers are a source of the problem (``assemble/chargers.py``)."""
    from ..assemble.chargers import StopChargers

    lay = problem.layout
    if lay is None or not any(isinstance(s, StopChargers) for s in getattr(lay, "sources", ())):
        return None
    scale = np.ones(problem.n)
    scale[lay.E] = CHARGER_E_UNIT_KJ
    return scale


# The objective reaches Clarabel multiplied by this, and its duals come back divided by it
# (x is the same). The interior point then takes fewer iterations: measured over the four
# example powertrains at 10 m (built-in line, Braunschweig, a held-out line) 717 -> 661 in
# all, every case fewer (72-118 against 80-122); at 2 m on the built-in line 156 -> 141
# (fine solves 29 -> 27, 32 -> 31), a held-out line 161 -> 142, Braunschweig 103 -> 99. 10
# took fewer on most (611 in all) but more on Braunschweig, whose tight budgets give the time
# rows duals 5-8x larger (2 m: 120 against 103); 30 more again (130 at 10 m); below 1 many
# more (0.1: 36 against 32 a solve, 0.01: 114). The speeds within 3e-6 m/s of the unscaled
# solve's on tight solves (the solver's noise at 1e-8)
OBJECTIVE_SCALE = 3.0


class _Scaled:
    """A problem's data in the units Clarabel sees: the columns' (``column_scale``) and the
    objective times ``OBJECTIVE_SCALE``."""

    def __init__(self, problem: ConicProblem):
        self.d = column_scale(problem)
        self.f = OBJECTIVE_SCALE
        if self.d is None:
            self.a = None
            self.p = self.q = self.f
        else:
            self.a = self.d[np.repeat(np.arange(problem.n), np.diff(problem.A.indptr))]  # per entry of A.data
            cols = np.repeat(np.arange(problem.n), np.diff(problem.P.indptr))
            self.p = self.f * self.d[cols] * self.d[problem.P.indices]  # per entry of P.data
            self.q = self.f * self.d

    def data(self, problem: ConicProblem) -> dict:
        a = problem.A.data if self.a is None else problem.A.data * self.a
        return {"P": problem.P.data * self.p, "q": problem.q * self.q, "A": a, "b": problem.b}

    def matrices(self, problem: ConicProblem):
        data = self.data(problem)
        P, A = problem.P.copy(), problem.A.copy()
        P.data, A.data = data["P"], data["A"]
        return P, data["q"], A, problem.b

    def values(self, p_entries: np.ndarray, p_values: np.ndarray, a_entries: np.ndarray, a_values: np.ndarray):
        """Some entries of ``P.data`` and ``A.data`` in Clarabel's units."""
        p = p_values * (self.p if np.isscalar(self.p) else self.p[p_entries])
        return p, a_values if self.a is None else a_values * self.a[a_entries]

    def x(self, x: np.ndarray) -> np.ndarray:
        return x if self.d is None else x * self.d

    def z(self, z: np.ndarray) -> np.ndarray:
        return z / self.f

    def objective(self, value: float) -> float:
        return value / self.f


def cones(problem: ConicProblem) -> list:
    out = []
    if problem.n_zero:
        out.append(clarabel.ZeroConeT(problem.n_zero))
    if problem.n_nonneg:
        out.append(clarabel.NonnegativeConeT(problem.n_nonneg))
    out.extend([clarabel.SecondOrderConeT(3)] * problem.n_soc)
    return out


@dataclass
class ConicSolution:
    x: np.ndarray
    status: clarabel.SolverStatus
    objective: float  # the problem's objective (its units: kN, kJ) plus its constant
    ipm_iterations: int
    solve_time_s: float  # wall time of solve()
    setup_time_s: float = 0.0  # solve_once: Clarabel's set-up of the solver (outside solve())
    gap: float = float("nan")  # |primal - dual objective| (the problem's units)
    z: np.ndarray | None = None  # dual of every row of the solver's problem (Clarabel's z)

    @property
    def solved(self) -> bool:
        """Solved, or AlmostSolved after the retry (reduced accuracy, kept in the status):
        every result is judged by the exact verification, never by this flag alone."""
        return self.status in SOLVED

    @property
    def infeasible(self) -> bool:
        return self.status in INFEASIBLE

    @property
    def status_name(self) -> str:
        return str(self.status)


class ConicSolver:
    """Owns a ``clarabel.DefaultSolver`` for ``problem``, whose values it pushes in place."""

    def __init__(self, problem: ConicProblem, **settings):
        self.problem = problem  # the problem of record (all rows)
        self.user_settings = settings
        self.settings = {**FAST_SETTINGS, **settings}
        # Clarabel fixes these when the solver is built; later updates must repeat them
        self._fixed = {k: self.settings[k] for k in IMMUTABLE_SETTINGS if k in self.settings}
        self.retries = 0
        start = time.perf_counter()
        self._scaled = _Scaled(problem)  # the columns' units Clarabel sees
        self._solver = clarabel.DefaultSolver(*self._scaled.matrices(problem), cones(problem), make_settings(**self.settings))
        self.setup_time_s = time.perf_counter() - start  # Clarabel's set-up (ordering, symbolic factor)
        self._setup_untaken = self.setup_time_s
        self._changed = problem.update.changed_entries() if problem.update is not None else None
        self._held: dict | None = None  # the values Clarabel holds, once a replace() needs them

    @property
    def rows(self) -> int:
        """Constraint rows Clarabel sees."""
        return self.problem.m

    def take_overhead_s(self) -> float:
        """Time spent outside solve() on the row set since the last call (none here)."""
        return 0.0

    def take_setup_s(self) -> float:
        """Clarabel's set-up time of the solvers built since the last call."""
        out, self._setup_untaken = self._setup_untaken, 0.0
        return out

    def settle(self, x: np.ndarray) -> None:
        """At an SCP solution: nothing to adapt for a plain solver."""

    def _apply(self, settings: dict) -> None:
        self._solver.update(settings=make_settings(**{**settings, **self._fixed}))

    def set_settings(self, settings: dict) -> None:
        """Interior-point settings for the next solves (user settings take precedence)."""
        self.settings = {**settings, **self.user_settings}
        self._apply(self.settings)

    def _hold(self, problem: ConicProblem) -> None:
        """Remember the values Clarabel now holds, so that the next ``replace`` pushes only
        those that differ (kept only by solvers that are moved: a one-off solve of a large
        grid does not pay for the copies)."""
        self._held = {k: v.copy() for k, v in self._scaled.data(problem).items()}

    def push(self, changed: tuple | None = None) -> None:
        """Push, in place, the current values of the entries a re-linearisation rewrites
        (or ``changed = (A.data positions, rows of b, P.data positions)``): Clarabel's
        partial update, about 4x cheaper than all of A."""
        a, b, q = self._changed if changed is None else changed
        p, s = self.problem, self._scaled
        values = {"b": p.b[b]}
        values["P"], values["A"] = s.values(q, p.P.data[q], a, p.A.data[a])
        self._solver.update(P=(q, values["P"]), A=(a, values["A"]), b=(b, values["b"]))
        held = self._held
        if held is not None:
            held["P"][q], held["A"][a], held["b"][b] = values["P"], values["A"], values["b"]

    def replace(self, problem: ConicProblem, same_pattern: bool = False) -> None:
        """Move the solver to ``problem`` (same sparsity pattern, e.g. another vehicle on the
        same grid) in place: the values of ``P, q, A, b`` that differ from those Clarabel
        holds are pushed. ``same_pattern``: the caller has checked the pattern."""
        if not (same_pattern or same_structure(problem, self.problem)):
            raise PatternError("the new problem's sparsity pattern differs; build a new solver")
        self.problem = problem
        self._changed = problem.update.changed_entries() if problem.update is not None else None
        held = self._held
        if (self._scaled.d is None) != (column_scale(problem) is None):
            raise PatternError("the new problem's column units differ (chargers); build a new solver")
        self._scaled = _Scaled(problem)
        new = self._scaled.data(problem)
        if held is None:  # the first move: all of it
            self._solver.update(**new)
            self._hold(problem)
            return
        parts = {}
        for name, values in new.items():
            where = np.flatnonzero(values != held[name])
            if where.size:
                parts[name] = (where, values[where])
                held[name][where] = values[where]
        if parts:
            self._solver.update(**parts)

    def solve(self) -> ConicSolution:
        """Solve; a numerical failure is retried once with Clarabel's defaults, then reported."""
        start = time.perf_counter()
        sol = _solve(self._solver)
        if sol.status in RETRY:
            self.retries += 1
            # a fresh solver with Clarabel's defaults (equilibration and refinement on) for
            # the retry; it stays in place for later solves, with the current settings
            current = self.settings
            p = self.problem
            built = make_settings(**self.user_settings)
            self._fixed = {k: getattr(built, k) for k in IMMUTABLE_SETTINGS}
            self._solver = clarabel.DefaultSolver(*self._scaled.matrices(p), cones(p), built)
            if self._held is not None:
                self._hold(p)
            sol = _solve(self._solver)
            self._apply(current)
        wall = time.perf_counter() - start
        return ConicSolution(
            x=self._scaled.x(np.asarray(sol.x)), z=self._scaled.z(np.asarray(sol.z)), status=sol.status,
            objective=self._scaled.objective(float(sol.obj_val)) + self.problem.constant_kj,
            ipm_iterations=int(sol.iterations), solve_time_s=wall,
            gap=self._scaled.objective(abs(float(sol.obj_val) - float(sol.obj_val_dual))),
        )


_kept = threading.local()  # the solvers solve_once keeps in this thread, inside keeping_solvers()


@contextmanager
def keeping_solvers(store: dict):
    """Within this block, :func:`solve_once` keeps its Clarabel solvers in ``store`` (one per
    structure and settings; the caller keeps ``store``, e.g. per route grid) and moves a kept
    one to the next problem of the same sparsity pattern in place (``replace``) instead of
    building a new one: a sweep's exact re-drives of one grid share the ordering and the
    symbolic factorisation. A solver that needed its retry is not kept (it now has other
    settings)."""
    before = getattr(_kept, "store", None)
    _kept.store = store
    try:
        yield store
    finally:
        _kept.store = before


# A re-drive's Clarabel solver is worth keeping for the next run up to this many nodes (its
# set-up is about a quarter of a re-drive; above, the memory of a second KKT system counts more)
KEEP_MAX_NODES = 20_000


def keeping(store: dict, n_nodes: int):
    """:func:`keeping_solvers` into ``store`` for a grid of ``n_nodes`` up to
    ``KEEP_MAX_NODES``, unless the caller already keeps them (a sweep's worker keeps one
    store per route grid): then its store serves."""
    if n_nodes > KEEP_MAX_NODES or getattr(_kept, "store", None) is not None:
        return nullcontext()
    return keeping_solvers(store)


def solve_once(problem: ConicProblem, **settings) -> ConicSolution:
    """Solve a one-off problem (a failure retried once, as always); the status is the caller's."""
    store = getattr(_kept, "store", None)
    if store is None:
        solver = ConicSolver(problem, **settings)
        sol = solver.solve()
        sol.setup_time_s = solver.setup_time_s
        return sol
    key = (problem.n_zero, problem.n_nonneg, problem.n_soc, problem.P.shape, problem.A.shape, problem.A.nnz,
           problem.P.nnz, tuple(sorted(settings.items())))
    solver = store.pop(key, None)
    setup_s = 0.0
    if solver is not None:
        try:
            solver.replace(problem)
        except PatternError:  # another pattern of the same size: a new solver
            solver = None
    if solver is None:
        solver = ConicSolver(problem, **settings)
        setup_s = solver.setup_time_s
    sol = solver.solve()
    sol.setup_time_s = setup_s
    if not solver.retries:
        store[key] = solver
    return sol
