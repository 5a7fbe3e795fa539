"""Sequential convex programming (paper Sec. V) with one persistent Clarabel solver.

Choose a reference v_r; solve the convex problem linearised at v_r; set v_r = v*; repeat
until ``sum |v_r - v*| ds / s_f <= eps`` (eq. (25)) or ``max_iterations``. Between
iterations only values change (tangent limits, loss and fuel coefficients): a numba kernel
rewrites them in the CSC arrays and only those entries are pushed into the solver in place.
The solver is rebuilt only when its row set changes: once, when row screening
(``screening.py``) leaves out the limit rows far from binding at the first solution, and
again only if a left-out row is ever violated (it is then put back).
"""

from __future__ import annotations

import time

import numpy as np

from ..assemble import KN, battery_force, build_scp_problem, relinearise
from ..model import Grid, Vehicle

from .conic import FAST_SETTINGS, ConicSolver
from ..errors import InfeasibleError, SolverError
from .evaluate import Evaluation, evaluate_profile
from .reference import check_schedule, initial_reference
from .result import Iteration, Result
from .screening import RowScreen
from .verify import verify

DEFAULT_EPS_MPS = 1e-3
DEFAULT_MAX_ITERATIONS = 20
# Interior-point settings: early SCP iterations only steer the reference, so they stop at
# 1e-6; once eq. (25) is within LOOSE_UNTIL * eps, the remaining solves use Clarabel's
# default 1e-8 tolerances. Both use conic.FAST_SETTINGS (no iterative refinement, no
# equilibration); a failed solve is retried once with Clarabel's defaults (SAFE_SETTINGS).
# 1e-5 saved 1-2 interior-point iterations per steering solve up to 22 000 nodes, but on
# Braunschweig at ds = 0.22 m (49 444 nodes) the tight solves after it then needed 111-119
# iterations and the SCP settled at a fixed point 1e-4 worse: 1e-6 stays.
LOOSE_SETTINGS = {**FAST_SETTINGS, "tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6, "tol_feas": 1e-6, "tol_ktratio": 1e-5}
FINAL_SETTINGS = FAST_SETTINGS
LOOSE_UNTIL = 10.0


def node_weights(grid: Grid) -> np.ndarray:
    """Trapezoidal distance weights of the nodes (sum = route length)."""
    w = np.zeros(grid.n_nodes)
    w[:-1] += 0.5 * grid.ds_m
    w[1:] += 0.5 * grid.ds_m
    return w


class ScpSolver:
    """Assemble once, then iterate: the lower layer for callers in sizing loops.

    >>> solver = ScpSolver(grid, vehicle)          # assembles at the initial reference
    >>> result = solver.run()                       # SCP to eq. (25), exact verification
    """

    def __init__(self, grid: Grid, vehicle: Vehicle, v_ref: np.ndarray | None = None,
                 use_numba: bool = True, loose_start: bool = True, table_reference: np.ndarray | None = None,
                 screen: bool = True, force_guess_n: tuple | None = None, **clarabel_settings):
        start = time.perf_counter()
        self.grid, self.vehicle, self.use_numba, self.loose_start = grid, vehicle, use_numba, loose_start
        check_schedule(grid, vehicle)
        self.user_reference = v_ref is not None
        self.v_initial = initial_reference(grid, vehicle) if v_ref is None else self._checked(v_ref)
        # the profile of the table's reference column (default: the initial reference)
        self.v_table = self.v_initial if table_reference is None else self._checked(table_reference)
        self.problem = build_scp_problem(grid, vehicle, self.v_initial, use_numba=use_numba)  # the full problem
        self.columns = self.problem.columns
        self.v_ref = self.v_initial.copy()
        # from the first solution on (from the start given forces expected near the optimum,
        # e.g. a coarser grid's), the solver sees only the limit rows near binding
        self.screen = RowScreen(self.problem) if screen else None
        if self.screen is not None and force_guess_n is not None:
            # the first solve already reduced, but not in the deceleration rows: a coarse
            # grid's speeds say little about the braking of single fine segments
            self.screen.screen(self._guess(force_guess_n), families=("em_torque", "power_limits", "speed_max", "speed_min"))
        # screened at an SCP solution (kept by later runs and set_vehicle: left-out rows that
        # bind for another vehicle are put back, the solver otherwise reused)
        self._settled = False
        self.solver = ConicSolver(self.problem if self.screen is None else self.screen.problem, **clarabel_settings)
        self.setup_time_s = self.solver.setup_time_s  # Clarabel's set-up of every solver built
        self._changed = self._changed_entries()
        self._screen_s = 0.0  # rebuilding the solver for a new row set, not yet in the history
        self.assembly_time_s = time.perf_counter() - start
        self._weights = node_weights(grid)

    def _checked(self, v_ref) -> np.ndarray:
        v = np.asarray(v_ref, dtype=float)
        if v.shape != (self.grid.n_nodes,):
            raise ValueError(f"reference speed must have one value per node ({self.grid.n_nodes}), got shape {v.shape}")
        if not np.all(np.isfinite(v)) or np.any(v < 0):
            raise ValueError("reference speed must be finite and >= 0 at every node")
        return v

    def set_vehicle(self, vehicle: Vehicle, v_ref: np.ndarray | None = None) -> float:
        """Another vehicle on the same grid (sizing loops): values are re-assembled and
        pushed into the existing Clarabel solver in place; its structure is reused.
        Returns the time taken. Raises ValueError if the pattern would change (e.g. the
        deceleration limit switched between finite and none)."""
        start = time.perf_counter()
        self._live_solver()
        check_schedule(self.grid, vehicle)
        self.user_reference = v_ref is not None
        v0 = initial_reference(self.grid, vehicle) if v_ref is None else self._checked(v_ref)
        problem = build_scp_problem(self.grid, vehicle, v0, use_numba=self.use_numba)
        if self.screen is not None:  # the same rows kept (checked on every solution as always)
            self.screen.use_full(problem)
        self._live_solver().update(problem if self.screen is None else self.screen.problem)
        self.problem, self.vehicle, self.v_initial, self.v_ref = problem, vehicle, v0, v0.copy()
        self._changed = self._changed_entries()
        self.v_table = v0
        self.assembly_time_s = time.perf_counter() - start
        return self.assembly_time_s

    def set_reference(self, v_ref: np.ndarray) -> float:
        """Re-linearise at ``v_ref`` and update the solver in place; returns the time taken."""
        start = time.perf_counter()
        self._live_solver()
        self.v_ref = self._checked(v_ref)
        relinearise(self.problem, self.v_ref, use_numba=self.use_numba)
        if self.screen is not None:
            self.screen.refresh()
        self._live_solver().update_entries(self._changed)
        return time.perf_counter() - start

    def solve_convex(self):
        """One convex solve at the current reference; returns (solution, node speeds).

        With screening, the solution is checked against every row of the full problem; if a
        left-out row is violated it is put back and the reference solved again (the
        returned solution counts the interior-point iterations and time of all solves)."""
        sol = self._live_solver().solve()
        while sol.solved and self.screen is not None:
            start = time.perf_counter()
            violated = self.screen.put_back(sol.x)
            if violated:
                self._new_solver()
            self._screen_s += time.perf_counter() - start
            if not violated:
                break
            again = self.solver.solve()  # a left-out row was violated: the same reference again
            again.ipm_iterations += sol.ipm_iterations
            again.solve_time_s += sol.solve_time_s
            sol = again
        if not sol.solved:
            return sol, None
        z = np.zeros(self.grid.n_nodes)
        col = self.columns
        z[col["free_nodes"]] = sol.x[col["z"]]
        return sol, np.sqrt(np.maximum(z, 0.0))

    def _new_solver(self) -> None:
        """A Clarabel solver for the screen's new row set, in the current settings."""
        user, settings, retries = self.solver.user_settings, self.solver.settings, self.solver.retries
        self.solver = None  # free the old KKT system before the new one is built
        self.solver = ConicSolver(self.screen.problem, **user)
        self.setup_time_s += self.solver.setup_time_s
        self.solver.set_settings(settings)
        self.solver.retries = retries
        self._changed = self._changed_entries()

    def _changed_entries(self) -> tuple:
        """Positions in the solver's problem of every value a re-linearisation rewrites."""
        u = self.problem.update
        a_pos, b_rows = np.concatenate([u.t_pos_a, u.l_pos]), u.t_pos_b
        if self.screen is not None:
            a_pos, b_rows = self.screen.carried(a_pos, b_rows)
        return np.unique(a_pos), np.unique(b_rows), np.unique(u.f_pos)

    def _guess(self, forces_n) -> np.ndarray:
        """A point near the expected optimum for screening: speeds of the reference, the
        given segment forces (F_M, F_G, F_B in N); the screened rows involve nothing else."""
        x = np.zeros(self.problem.n)
        col = self.columns
        x[col["z"]] = self.v_ref[col["free_nodes"]] ** 2
        f_m, f_g, f_b = (np.asarray(f, dtype=float) / KN for f in forces_n)
        for f in (f_m, f_g, f_b):
            if f.shape != (self.grid.n_segments,):
                raise ValueError(f"force guess must have one value per segment ({self.grid.n_segments}), got {f.shape}")
        x[col["FM"]], x[col["FG"]] = f_m, f_g
        # F_B is a difference of battery energies: integrate it (the cyclic closure may miss)
        x[col["E"]] = -np.concatenate([[0.0], np.cumsum(self.grid.ds_m * f_b)[:-1]])
        return x

    def _forces(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The SCP solution's segment forces (F_M, F_G, F_B) in N."""
        col = self.columns
        return x[col["FM"]] * KN, x[col["FG"]] * KN, battery_force(x, col, self.grid) * KN

    def _iterate_forces(self, sol, v):
        col = self.columns
        f_m, f_g, f_b = self._forces(sol.x)
        return verify(self.grid, self.vehicle, v, f_m, f_g, f_b, float(sol.x[col["E"][0]]) * 1e3), (f_m, f_g, f_b)

    def run(self, eps_mps: float = DEFAULT_EPS_MPS, max_iterations: int = DEFAULT_MAX_ITERATIONS,
            evaluate: bool = True, release: bool = False) -> Result:
        """SCP to eq. (25); then the optimum is driven exactly and verified (the reference
        when ``result.reference`` is first read). ``evaluate=False`` (a continuation level,
        only its speed is used) skips that step and the result is never ``ok``.
        ``release=True`` (one-shot solves) frees the Clarabel solver before the exact
        re-drive, so the two never hold memory at once; this solver cannot run again."""
        if not eps_mps > 0:
            raise ValueError(f"eps must be > 0 m/s, got {eps_mps!r}")
        if int(max_iterations) < 1:
            raise ValueError(f"max_iterations must be >= 1, got {max_iterations!r}")
        start = time.perf_counter()
        history: list[Iteration] = []
        converged = False
        update_s = 0.0
        sol = v = None
        notes: list[str] = []
        final = not self.loose_start  # loose interior-point tolerances until the SCP is close
        self._live_solver().set_settings(FINAL_SETTINGS if final else LOOSE_SETTINGS)
        for it in range(1, int(max_iterations) + 1):
            if it > 1:
                update_s = self.set_reference(v)
            sol, v_new = self.solve_convex()
            if v_new is None and it == 1 and self.user_reference and sol.status.endswith("PrimalInfeasible"):
                # the paper's warning: a poor reference can make the first problem infeasible
                # (tangents cut speeds above sqrt(3) v_r); restart from the derived reference
                notes.append("the first convex problem was infeasible at the given reference; "
                             "restarted from the automatic reference")
                update_s = self.set_reference(initial_reference(self.grid, self.vehicle))
                sol, v_new = self.solve_convex()
            if v_new is None:
                self._fail(sol, it, history)
            delta = float(np.sum(np.abs(v_new - self.v_ref) * self._weights) / self.grid.length_m)
            history.append(Iteration(it, delta, sol.objective / 1e3, sol.status, sol.ipm_iterations,
                                     sol.solve_time_s, update_s + self._screen_s, "final" if final else "loose",
                                     self.solver.problem.m))
            self._screen_s = 0.0
            v = v_new
            if self.screen is not None and not self._settled and not (delta <= eps_mps and final):
                # from the first solution on, the solver sees only the limit rows near binding
                # there (on the built-in line and the cycles tried, none far from binding at the
                # first solution bound later; one that does costs one more solve)
                self._settled = True
                start_screen = time.perf_counter()
                if self.screen.screen(sol.x):
                    self._new_solver()
                self._screen_s += time.perf_counter() - start_screen  # counted with the next solve
            if delta <= eps_mps and final:
                converged = True
                break
            if not final and delta <= LOOSE_UNTIL * eps_mps:
                final = True  # the stopping rule is only ever met by a tight solve
                self.solver.set_settings(FINAL_SETTINGS)
        setup_s, self.setup_time_s = self.setup_time_s, 0.0  # each result reports the set-ups since the last
        if release:
            self.release()
        if not evaluate:
            skipped = "not evaluated (a continuation level: only its speed is used)"
            f_m, f_g, f_b = self._forces(sol.x)  # the SCP's own
            optimum = Evaluation(v_mps=v, drivable=False, reason=skipped, f_m_n=f_m, f_g_n=f_g, f_b_n=f_b)
            return Result(
                grid=self.grid, vehicle=self.vehicle, optimum=optimum,
                reference_v_mps=self.v_table, evaluate_reference=False, converged=converged,
                history=history, status="not verified", assembly_time_s=self.assembly_time_s,
                solve_time_s=self.assembly_time_s + (time.perf_counter() - start), eps_mps=eps_mps,
                max_iterations=int(max_iterations), notes=notes, clarabel_setup_time_s=setup_s,
            )
        optimum = evaluate_profile(self.grid, self.vehicle, v)
        if not optimum.drivable:
            # keep the SCP's own power split so the failure is visible in the verification
            check, (f_m, f_g, f_b) = self._iterate_forces(sol, v)
            optimum = Evaluation(v_mps=v, drivable=False, reason=optimum.reason, f_m_n=f_m, f_g_n=f_g,
                                 f_b_n=f_b, verification=check)
        total = self.assembly_time_s + (time.perf_counter() - start)
        status = "optimal" if converged and optimum.drivable and optimum.verification.ok else (
            "not converged" if not converged else "not verified")
        return Result(
            grid=self.grid, vehicle=self.vehicle, optimum=optimum, reference_v_mps=self.v_table, converged=converged,
            history=history, status=status, assembly_time_s=self.assembly_time_s, solve_time_s=total,
            eps_mps=eps_mps, max_iterations=int(max_iterations), notes=notes, clarabel_setup_time_s=setup_s,
        )

    def release(self) -> None:
        """Free the Clarabel solver (its KKT system and factors dominate the memory) and
        the assembled problems."""
        self.solver = self.screen = self.problem = None

    def _live_solver(self) -> ConicSolver:
        if self.solver is None:
            raise RuntimeError("this ScpSolver was released (run(release=True)); build a new one")
        return self.solver

    def _lacking_time(self) -> str:
        """Which intervals lack time, from the same problem with elastic budgets."""
        elastic = build_scp_problem(self.grid, self.vehicle, self.v_ref, use_numba=self.use_numba, elastic=True)
        sol = ConicSolver(elastic, **FAST_SETTINGS).solve()
        if not sol.solved:
            return "; it stays infeasible with unlimited time, so a limit other than the schedule decides"
        extra = sol.x[elastic.columns["extra_s"]]
        short = np.flatnonzero(extra > 1e-3 * np.maximum(self.grid.budget_s, 1.0))
        if not short.size:
            return ""
        stops = self.grid.route.stop_positions_m
        parts = [f"interval {j} ({stops[j]:g} m -> {stops[j + 1]:g} m) needs about {self.grid.budget_s[j] + extra[j]:.1f} s "
                 f"(budget {self.grid.budget_s[j]:g} s)" for j in short[:5]]
        more = f" and {short.size - 5} more" if short.size > 5 else ""
        return ("; with this vehicle's battery window and power limits (at this linearisation) "
                + ", ".join(parts) + more)

    def _fail(self, sol, it: int, history) -> None:
        if sol.status in ("PrimalInfeasible", "AlmostPrimalInfeasible"):
            where = "the first convex problem" if it == 1 else f"SCP iteration {it}"
            ref = evaluate_profile(self.grid, self.vehicle, self.v_ref)
            why = f"; the reference itself is not drivable: {ref.reason}" if not ref.drivable else ""
            raise InfeasibleError(f"{where} is infeasible at this reference speed{why}{self._lacking_time()}")
        raise SolverError(f"SCP iteration {it}: Clarabel stopped with status {sol.status}", sol.status)
