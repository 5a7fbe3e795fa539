"""Sequential convex programming (paper Sec. V) with one persistent Clarabel solver.

Choose a reference v_r; solve the convex problem linearised at v_r; set v_r = v*; repeat
until ``sum |v_r - v*| ds / s_f <= eps`` (eq. (25)) or ``max_iterations``. Between
iterations only values change (tangent limits, loss and fuel coefficients): a numba kernel
rewrites them in the CSC arrays and only those entries are pushed into the solver in place.
The solver is rebuilt only when its row set changes: once, when row screening
(``screening.py``) leaves out the limit rows far from binding at the first solution, and
again only if a left-out row is ever violated (it is then put back). The loop talks to one
solver object and asks the problem's layout for the speeds and forces of a solution.
"""

from __future__ import annotations

import dataclasses
import time
from contextlib import nullcontext
from functools import partial

import numpy as np

from ..assemble import build_scp_problem, relinearise
from ..assemble.scp_problem import proximal_constant_kj
from ..defaults import DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS
from ..errors import InfeasibleError, InputError, ReleasedError, SolverError
from ..model import Grid, Vehicle
from ..model.physics import segment_times_s
from ..model.units import KWH_J
from .acceleration import ReferenceAccelerator
from .ahead import SensitivitiesAhead
from .conic import FAST_SETTINGS, ConicSolver, keeping
from .evaluate import Evaluation, evaluate_profile
from .optima import Optima
from .reference import check_schedule, initial_reference
from .result import Iteration, Result
from .screening import ScreenedSolver
from .sensitivity import DualPoint
from .start import Start
from .verify import verify

# Interior-point settings: early SCP iterations only steer the reference, so they stop at
# 1e-6; once eq. (25) is within LOOSE_UNTIL * eps, the remaining solves use Clarabel's
# default 1e-8 tolerances. Both use conic.FAST_SETTINGS (no iterative refinement, no
# equilibration); a failed solve is retried once with Clarabel's defaults (conic.RETRY).
# 1e-5 saved 1-2 interior-point iterations per steering solve up to 22 000 nodes, but on
# Braunschweig at ds = 0.22 m (49 444 nodes) the tight solves after it then needed 111-119
# iterations and the SCP settled at a fixed point 1e-4 worse: 1e-6 stays.
LOOSE_SETTINGS = {**FAST_SETTINGS, "tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6, "tol_feas": 1e-6, "tol_ktratio": 1e-5}
LOOSE_UNTIL = 10.0
# A sizing loop (set_vehicle's default start) whose last case moved the optimum by more than
# eps: the first solve from the nearest vehicle's optimum cannot meet eq. (25), so it only
# steers, at these tolerances; the next solves are tight. Measured, 12 battery scales 0.6-5
# on the 12-interval line at 10 m: 656 interior-point iterations in all against 701, the
# same 28 solves, fuel within 1e-8; at 1e-4 687 iterations and 30 solves (a steering
# solution too far off for the next to meet eq. (25))
STEER_SETTINGS = {**FAST_SETTINGS, "tol_gap_abs": 1e-5, "tol_gap_rel": 1e-5, "tol_feas": 1e-5, "tol_ktratio": 1e-3}
# A flat optimum (e.g. a battery-electric bus on a downhill route, where many profiles use
# the same energy to 1e-7) lets each convex solve land elsewhere on it, and eq. (25) is never
# met (measured: deltas of 0.01-0.08 m/s for 30 solves, objective equal to 1e-6). After
# STALL_ITERATIONS solves without a new smallest delta, a proximal term
# PROX_RHO/2 sum w (z - z_r)^2 (w: eq. (25)'s weights over the route length) holds each solve
# near its reference; it and its gradient vanish at a fixed point z = z_r, so what the loop
# converges to is a fixed point of the paper's SCP (the same prototype converged in 10
# solves with 0.01 and 0.1; 1.0 slowed it).
STALL_ITERATIONS = 3
PROX_RHO = 0.05  # kJ per (m^2/s^2)^2
# set_vehicle's default: start the next run from the verified optimum of the nearest vehicle
# solved on this grid (the last one in a loop that moves one size one way)
LAST_OPTIMUM = "last optimum"
# the note of a run whose extrapolated start made the first convex problem infeasible
EXTRAPOLATED_NOTE = ("the first convex problem was infeasible at the start extrapolated from two solved vehicles; "
                     "restarted from the nearest one's optimum")
# A wait counted on dt columns whose time cones are this much slack (s, summed over the
# interval before it) in a tight solve, where the energy it hides reaches the battery's
# checks, is counted on tangents from then on (``_tangent_waits``): 1 ms of 25 kW of
# auxiliaries is 25 J, below the battery checks' tolerance on the smallest pack
WAIT_SLACK_S = 1e-3
# the note of a run whose given reference made the first convex problem infeasible
RESTART_NOTE = "the first convex problem was infeasible at the given reference; restarted from the automatic reference"


def node_weights(grid: Grid) -> np.ndarray:
    """Trapezoidal distance weights of the nodes (sum = route length)."""
    return grid.node_weights_m


class ScpSolver:
    """Assemble once, then iterate: the lower layer for callers in sizing loops.

    >>> solver = ScpSolver(grid, vehicle)          # assembles at the initial reference
    >>> result = solver.run()                       # SCP to eq. (25), exact verification

    ``start`` (from ``continuation.py``) is a coarser grid's optimum handed down: the first
    reference, and segment forces at which the first solve is already screened.
    """

    def __init__(self, grid: Grid, vehicle: Vehicle, v_ref: np.ndarray | None = None,
                 use_numba: bool = True, table_reference: np.ndarray | None = None,
                 screen: bool = True, start: Start | None = None, **clarabel_settings):
        begin = time.perf_counter()
        self.grid, self.vehicle, self.use_numba = grid, vehicle, use_numba
        if start is not None:
            v_ref = start.v_ref_mps
        t_min = check_schedule(grid, vehicle)
        self.user_reference = v_ref is not None
        self.v_initial = initial_reference(grid, vehicle, t_min) if v_ref is None else self._checked(v_ref)
        # the profile of the table's reference column (default: the initial reference)
        self.v_table = self.v_initial if table_reference is None else self._checked(table_reference)
        self.tangent_waits = np.zeros(grid.stop_nodes.size, dtype=bool)  # waits counted on tangents
        self._screen, self._settings = screen, clarabel_settings
        self.problem = build_scp_problem(grid, vehicle, self.v_initial, use_numba=use_numba)  # the full problem
        self.layout = self.problem.layout
        self.v_ref = self.v_initial.copy()
        # with screening, from the first solution on (from the start, given forces expected
        # near the optimum) the solver sees only the limit rows near binding
        guess = None if not screen or start is None or start.forces_n is None else self.layout.point(self.v_ref, start.forces_n)
        self.solver = self._new_solver(guess)
        # the first solve's rows are screened at a guess, not at an SCP solution: one it
        # violates by a left-out row only steers where eq. (25) cannot hold (``run``)
        self._guessed = guess is not None
        # every solve is kept when it violates a left-out row, the row put back for the next
        # (a continuation level, whose optimum only shapes a start: ``continuation.py``)
        self.relaxed_steers = False
        self.assembly_time_s = time.perf_counter() - begin
        self._weights = node_weights(grid)
        self.last_optimum_mps: np.ndarray | None = None  # of the last run that verified
        self.optima = Optima()  # every verified optimum by vehicle: set_vehicle starts from the nearest
        self.warm = False  # the reference is the last optimum (set_vehicle): run() starts tight
        self.steer_first = False  # ... but its first solve only steers (STEER_SETTINGS)
        self.relaxed_rows = 0  # left-out rows the last solution violates (``solve_convex``)
        self._moved = False  # the last warm run's first delta was above eps
        self.start_kind = ""  # where set_vehicle's start came from: "own", "extrapolated", "nearest"
        self._nearest_start = None  # an extrapolated start's fallback (set_vehicle)
        self._redrive_solvers: dict = {}  # the exact re-drive's Clarabel solver, kept across runs

    @property
    def stage(self) -> str:
        """The grid, as progress reports name it."""
        return f"ds {float(np.mean(self.grid.ds_m)):.2f} m ({self.grid.n_nodes} nodes)"

    def _checked(self, v_ref) -> np.ndarray:
        v = np.asarray(v_ref, dtype=float)
        if v.shape != (self.grid.n_nodes,):
            raise InputError(f"reference speed must have one value per node ({self.grid.n_nodes}), got shape {v.shape}")
        if not np.all(np.isfinite(v)) or np.any(v < 0):
            raise InputError("reference speed must be finite and >= 0 at every node")
        return v

    def set_vehicle(self, vehicle: Vehicle, v_ref: np.ndarray | None | str = LAST_OPTIMUM) -> float:
        """Another vehicle on the same grid (sizing loops): values are re-assembled and
        pushed into the existing Clarabel solver in place; its structure (and the screened
        row set) is reused. The next ``run()`` starts from the verified optimum of the
        nearest vehicle this solver has solved (``v_ref`` left out; the last one in a loop
        that moves one size one way, a vehicle's own if solved before; extrapolated through
        the two nearest on a line of sizes where that line's last step showed it to land
        nearer, ``Optima.start``; ``start_kind`` says which; the first solve then already
        tight, as a sweep's warm start: a neighbouring size needs one or two solves, a size
        met before one), from ``v_ref`` (m/s per node)
        if given, or from the automatic reference with ``v_ref=None`` (also when there is no
        optimum yet); the table's reference column is the automatic one. Returns the time
        taken. Raises PatternError if the pattern would change (e.g. the deceleration limit
        switched between finite and none)."""
        begin = time.perf_counter()
        solver = self._live_solver()
        t_min = check_schedule(self.grid, vehicle)
        warm = isinstance(v_ref, str) and v_ref == LAST_OPTIMUM
        how = ""  # where a warm start came from (Optima.start)
        self._nearest_start = None  # an extrapolated start's fallback: the nearest optimum
        if warm:
            v_ref, how = self.optima.start(vehicle, self.grid.v_min_mps, self.grid.v_max_mps)
            if v_ref is None:  # none comparable (another powertrain): the last, if any
                v_ref = self.last_optimum_mps
            elif how == "extrapolated":
                self._nearest_start = self.optima.nearest(vehicle)
        self.user_reference = v_ref is not None
        auto = initial_reference(self.grid, vehicle, t_min) if v_ref is None else None
        v0 = auto if v_ref is None else self._checked(v_ref)
        problem = build_scp_problem(self.grid, vehicle, v0, use_numba=self.use_numba, tangent_waits=self.tangent_waits,
                                    like=self.problem)  # the pattern's order and positions reused
        solver.replace(problem)
        self.problem, self.layout, self.vehicle, self.v_initial, self.v_ref = problem, problem.layout, vehicle, v0, v0.copy()
        # the table's reference column is the automatic reference; from the last optimum the
        # run does not need it, so the result derives it on first use (a fifth of set_vehicle)
        self.v_table = v0 if auto is not None or not warm else partial(initial_reference, self.grid, vehicle, t_min)
        self.warm = warm and v_ref is not None  # run() then starts tight
        self.steer_first = self.warm and self._moved and how != "own"
        self.start_kind = how if self.warm else ""
        self.assembly_time_s = time.perf_counter() - begin
        return self.assembly_time_s

    def set_reference(self, v_ref: np.ndarray) -> float:
        """Re-linearise at ``v_ref`` and update the solver in place; returns the time taken."""
        begin = time.perf_counter()
        solver = self._live_solver()
        self.v_ref = self._checked(v_ref)
        relinearise(self.problem, self.v_ref, use_numba=self.use_numba)
        if self.problem.update.prox_rho:
            solver.replace(self.problem)  # P and q change too: the values that differ are pushed
        else:
            solver.push()
        return time.perf_counter() - begin

    def solve_convex(self, steers_above: float | None = None):
        """One convex solve at the current reference; returns (solution, node speeds), the
        speeds None if it failed. With screening, the solution is one of the full problem,
        except with ``steers_above`` (m/s): a solution that violates left-out rows with a
        delta above it (it only steers: eq. (25) cannot hold) is kept as it is, the rows put
        back for the next solve (``relaxed_rows`` says how many it violates)."""
        solver = self._live_solver()
        if steers_above is None or not isinstance(solver, ScreenedSolver):
            sol = solver.solve()
            self.relaxed_rows = 0
        else:
            sol = solver.solve(lambda x: self._delta(self.layout.speeds_mps(x)) > steers_above)
            self.relaxed_rows = solver.relaxed
        return sol, (self.layout.speeds_mps(sol.x) if sol.solved else None)

    def _delta(self, v: np.ndarray) -> float:
        """eq. (25)'s measure of ``v`` from the reference (m/s)."""
        return float(np.sum(np.abs(v - self.v_ref) * self._weights) / self.grid.length_m)

    def run(self, eps_mps: float = DEFAULT_EPS_MPS, max_iterations: int = DEFAULT_MAX_ITERATIONS,
            evaluate: bool = True, release: bool = False, progress=None, tight_start: bool | None = None,
            accelerate: bool = True, sensitivities=None) -> Result:
        """SCP to eq. (25); then the optimum is driven exactly and verified (the reference
        when ``result.reference`` is first read). Where eq. (25) holds but the exact re-check
        refuses the optimum by a hair (a limit binding where the battery loss is still
        linearised at a reference up to eps away: measured on a day with the battery floor
        binding, 11.91 kN demanded against 11.90 kN at one node after one tight solve), the
        SCP goes on from that optimum within ``max_iterations`` (a solver released for the
        re-drive is assembled afresh there), and its notes say so. ``sensitivities``: the
        keys of ``Result.sensitivities_of`` a caller will ask for (a sizing step), computed
        on a thread while the optimum is re-driven (``ahead.py``).
        The rest as :meth:`_run_once`."""
        result = self._run_once(eps_mps, max_iterations, evaluate, release, progress, tight_start, accelerate,
                                sensitivities)
        left = int(max_iterations) - result.iterations
        if result.status != "not verified" or not result.converged or not evaluate or left < 1:
            return result
        ev = result.optimum
        why = ev.reason or ", ".join(c.name for c in (ev.verification.checks if ev.verification else ()) if not c.ok)
        solver = self
        if self.solver is None:  # released before the re-drive
            solver = ScpSolver(self.grid, self.vehicle, v_ref=result.speed_mps, use_numba=self.use_numba,
                               table_reference=self.v_table, screen=self._screen, **self._settings)
        else:
            solver.set_reference(result.speed_mps)
        again = solver._run_once(eps_mps, left, evaluate, release, progress, True, accelerate, sensitivities)
        first = len(result.history)
        again.history = result.history + [dataclasses.replace(h, iteration=first + h.iteration) for h in again.history]
        again.notes = [*result.notes, f"eq. (25) held after {first} SCP solves but the exact re-check refused the "
                       f"optimum ({why}); the SCP went on from it", *again.notes]
        again.solve_time_s += result.solve_time_s
        return again

    def _run_once(self, eps_mps: float = DEFAULT_EPS_MPS, max_iterations: int = DEFAULT_MAX_ITERATIONS,
                  evaluate: bool = True, release: bool = False, progress=None, tight_start: bool | None = None,
                  accelerate: bool = True, sensitivities=None) -> Result:
        """SCP to eq. (25); then the optimum is driven exactly and verified (the reference
        when ``result.reference`` is first read). ``evaluate=False`` (a continuation level,
        only its speed is used) skips that step and the result is never ``ok``.
        ``release=True`` (one-shot solves) frees the Clarabel solver before the exact
        re-drive, so the two never hold memory at once; this solver cannot run again.
        ``progress(stage, iteration)`` is called after every SCP iteration (``stage`` names
        the grid) and once before the exact re-drive (``iteration`` None).
        ``tight_start=True`` (the reference is a nearby case's optimum, e.g. a sweep's warm
        start): the first solve already uses the final tolerances, so eq. (25) can be met by
        it; if its delta is above ``LOOSE_UNTIL * eps`` (or the reference is replaced by the
        automatic one) the loop steers with the loose tolerances as usual. Left out: True
        when ``set_vehicle`` started this run from the last optimum; then, where the last such
        run's first delta was above ``eps`` and the start is another vehicle's optimum, the
        first solve only steers (``STEER_SETTINGS``) and the following ones are tight.
        ``accelerate``: safeguarded Anderson acceleration of the reference where the plain
        iteration contracts slowly (``acceleration.py``; the fixed point is the same)."""
        if not eps_mps > 0:
            raise InputError(f"eps must be > 0 m/s, got {eps_mps!r}")
        if int(max_iterations) < 1:
            raise InputError(f"max_iterations must be >= 1, got {max_iterations!r}")
        begin = time.perf_counter()
        history: list[Iteration] = []
        converged = False
        update_s = 0.0
        sol = v = None
        notes: list[str] = []
        # loose interior-point tolerances until the SCP is close (from a nearby optimum: tight)
        # a start from set_vehicle's last optimum stays tight after its first solve even when
        # that one's delta is above LOOSE_UNTIL * eps (measured, 12 battery scales 0.6-5 on a
        # 12-interval line at 10 m: 31 solves and 772 interior-point iterations against 38 and
        # 910 when loosened: a loose second solve costs a third); only its first may steer
        final = bool(self.warm if tight_start is None else tight_start)
        # a sizing loop's first solve from another vehicle's optimum, where the last moved it
        # by more than eps, steers (STEER_SETTINGS); every later one is tight (with a single
        # solve allowed, that one is tight: it alone can meet eq. (25))
        steering = tight_start is None and self.steer_first and int(max_iterations) > 1
        warm_run, final = self.warm and tight_start is None, final and not steering
        stalled, smallest = 0, np.inf  # solves since the smallest delta, and it
        nearest, self._nearest_start = self._nearest_start, None  # for this run's first solve only
        solver = self._live_solver()
        solver.set_settings(STEER_SETTINGS if steering else FAST_SETTINGS if final else LOOSE_SETTINGS)
        acc = ReferenceAccelerator(self._weights) if accelerate else None
        for it in range(1, int(max_iterations) + 1):
            if it > 1:
                update_s = self.set_reference(v if acc is None else v_next)
            # a sizing loop's solve that only steers is not repeated for a row it violates, nor
            # the first from a coarser level's start (rows screened at its forces): on held-out
            # lines at 2 m (bench/lines_2m.py) that repeat was 30-36 interior-point iterations
            # of 61-67, and its delta (0.02 m/s) was far above eps either way
            steers = -np.inf if self.relaxed_steers else eps_mps if warm_run or (it == 1 and self._guessed) else None
            sol, v_new = self.solve_convex(steers)
            step = "accelerated" if acc is not None and acc.accelerated else "plain"
            if v_new is None and step == "accelerated":  # safeguard: the plain step instead
                step, failed = "plain, extrapolation failed", sol
                update_s += self.set_reference(acc.fall_back())
                sol, v_new = self._solve_again(failed)
            if v_new is None and it == 1 and sol.infeasible and nearest is not None:
                # an extrapolated start the new vehicle cannot follow: the nearest optimum
                notes.append(EXTRAPOLATED_NOTE)
                update_s = self.set_reference(nearest)
                sol, v_new = self._solve_again(sol, steers)
            if v_new is None and it == 1 and self.user_reference and sol.infeasible:
                # the paper's warning: a poor reference can make the first problem infeasible
                # (tangents cut speeds above sqrt(3) v_r); restart from the derived reference
                notes.append(RESTART_NOTE)
                if final or steering:  # the automatic reference is far from the optimum: steer loosely
                    final = steering = False
                    solver.set_settings(LOOSE_SETTINGS)
                update_s = self.set_reference(initial_reference(self.grid, self.vehicle, check_schedule(self.grid, self.vehicle)))
                sol, v_new = self.solve_convex()
            if v_new is None:
                self._fail(sol, it, history)
            delta = self._delta(v_new)
            if self.relaxed_rows:
                notes.append(f"SCP iteration {it}: its solution violates {self.relaxed_rows} limit row(s) screening "
                             f"left out; they are back for the next solve, and this one (delta {delta:.3g} m/s, above "
                             f"eps) only steers the reference")
            # row-set changes (screening, put-back) are counted with the solve that follows them
            objective_kj = sol.objective + proximal_constant_kj(self.problem, self.v_ref)
            history.append(Iteration(it, delta, objective_kj / 1e3, sol.status_name, sol.ipm_iterations,
                                     sol.solve_time_s, update_s + solver.take_overhead_s(),
                                     "final" if final else "loose", getattr(solver, "solved_rows", solver.rows), step))
            if progress is not None:
                progress(self.stage, history[-1])
            v = v_new
            # judged on tight solves only: a loose one leaves cones slack by solver noise (1.05 ms
            # at the first solve of hybrid_signal_not_converged's halt at red, 1e-4 s once tight)
            slack = self._tangent_waits(sol.x, v_new) if final and not self.relaxed_rows and it < int(max_iterations) else ""
            if slack:
                notes.append(f"SCP iteration {it}: {slack}")
                solver = self._live_solver()  # a new one: the tangents' columns and rows
                solver.set_settings(FAST_SETTINGS)
                if acc is not None:
                    acc.restart()  # another map
                stalled, smallest = 0, np.inf
                v_next = v
                continue
            if delta <= eps_mps and final:
                converged = True
                break
            stalled = stalled + 1 if delta >= smallest else 0
            smallest = min(smallest, delta)
            if stalled >= STALL_ITERATIONS and not self.problem.update.prox_rho:
                self.problem.update.prox_rho = PROX_RHO
                if acc is not None:
                    acc.restart()  # another map (same fixed point)
                notes.append(f"SCP iteration {it}: {STALL_ITERATIONS} solves without a smaller delta (a flat "
                             f"optimum); a proximal term, zero at a fixed point, holds the next solves near "
                             f"their reference")
            # from the first solution on, a screening solver shows only the limit rows near
            # binding there (on the built-in line and the cycles tried, none far from binding
            # at the first solution bound later; one that does costs one more solve)
            solver.settle(sol.x)
            if steering:  # the steering solve is done: eq. (25) is judged on tight ones
                steering, final = False, True
                solver.set_settings(FAST_SETTINGS)
            elif not final and delta <= LOOSE_UNTIL * eps_mps:
                final = True  # the stopping rule is only ever met by a tight solve
                solver.set_settings(FAST_SETTINGS)
            elif final and it == 1 and tight_start and delta > LOOSE_UNTIL * eps_mps:
                final = False  # the start was not near this vehicle's optimum: steer loosely
                solver.set_settings(LOOSE_SETTINGS)
            if acc is not None:
                if self.relaxed_rows:
                    acc.restart()  # the pair is of a relaxation: another map
                v_next = acc.next_reference(self.v_ref, v, delta)
        if warm_run and history:  # does the loop move the optimum by more than eps a case?
            self._moved = history[0].delta_mps > eps_mps
        setup_s = solver.take_setup_s()  # each result reports the set-ups since the last
        del solver  # so that release() really frees the KKT system before the exact re-drive
        if release:
            self.release()
        if not evaluate:
            skipped = "not evaluated (a continuation level: only its speed is used)"
            f_m, f_g, f_b = self.layout.forces_n(sol.x)  # the SCP's own
            optimum = Evaluation(v_mps=v, drivable=False, reason=skipped, f_m_n=f_m, f_g_n=f_g, f_b_n=f_b)
            return Result(
                grid=self.grid, vehicle=self.vehicle, optimum=optimum,
                reference_v_mps=self.v_table, evaluate_reference=False, converged=converged,
                history=history, status="not verified", assembly_time_s=self.assembly_time_s,
                solve_time_s=self.assembly_time_s + (time.perf_counter() - begin), eps_mps=eps_mps,
                max_iterations=int(max_iterations), notes=notes, clarabel_setup_time_s=setup_s,
            )
        own = (*self.layout.forces_n(sol.x), self.layout.battery_start_j(sol.x),  # the SCP's power split
               self.layout.own_values(sol.x))
        if progress is not None:
            progress(self.stage, None)
        # The optimum is driven afresh (the fixed-speed problem, exact limits and losses): the
        # SCP's own split made exact (drive_with_split) would save that solve (10 m: 0.1 s of
        # 1.3 s; 2 m: 0.8 s of 7.6 s) but reports 1e-6 to 7e-6 more fuel and shifts braking
        # energy by about 1 % (measured on the built-in line and Braunschweig): it is the
        # fallback when the fixed-speed solve fails
        # a solver that runs again (a sizing loop) keeps the re-drive's Clarabel solver: the
        # next vehicle's fixed-speed problem has its pattern, so ordering and symbolic
        # factorisation serve again (a one-shot solve keeps nothing)
        dual_point = DualPoint(sol.x, sol.z, self.v_ref.copy(), self.use_numba,
                               self.tangent_waits.copy()) if converged else None
        ahead = SensitivitiesAhead(self.grid, self.vehicle, dual_point, sensitivities) if (
            sensitivities is not None and dual_point is not None) else None
        with keeping(self._redrive_solvers, self.grid.n_nodes) if not release else nullcontext():
            optimum = evaluate_profile(self.grid, self.vehicle, v, fallback=own if converged else None)
        if optimum.note:
            notes.append(optimum.note)
        if not optimum.drivable:
            # keep the SCP's own power split so the failure is visible in the verification
            f_m, f_g, f_b, e0, extra = own
            check = verify(self.grid, self.vehicle, v, f_m, f_g, f_b, e0, extra)
            optimum = Evaluation(v_mps=v, drivable=False, reason=optimum.reason, f_m_n=f_m, f_g_n=f_g,
                                 f_b_n=f_b, own=extra, verification=check)
        ahead = None if ahead is None else (ahead.keys, ahead.result())
        total = self.assembly_time_s + (time.perf_counter() - begin)
        status = "optimal" if converged and optimum.verified else (
            "not converged" if not converged else "not verified")
        if status == "optimal":
            self.last_optimum_mps = v.copy()
            self.optima.add(self.vehicle, v)
        result = Result(
            grid=self.grid, vehicle=self.vehicle, optimum=optimum, reference_v_mps=self.v_table, converged=converged,
            history=history, status=status, assembly_time_s=self.assembly_time_s, solve_time_s=total,
            eps_mps=eps_mps, max_iterations=int(max_iterations), notes=notes, clarabel_setup_time_s=setup_s,
            dual_point=dual_point,
        )
        result._ahead = ahead
        return result

    def _solve_again(self, failed, steers=None):
        """``solve_convex(steers)`` at a reference set anew after the solve ``failed`` (an
        extrapolation's problem failed): that solve's interior-point iterations and time
        counted in the new one's."""
        sol, v_new = self.solve_convex(steers)
        sol.ipm_iterations += failed.ipm_iterations
        sol.solve_time_s += failed.solve_time_s
        return sol, v_new

    def _tangent_waits(self, x: np.ndarray, v: np.ndarray) -> str:
        """Where a wait on dt columns has slack time cones in solution ``x`` (speeds ``v``),
        the problem is rebuilt with those waits counted on tangents (``assemble``:
        ``scp_problem.wait_rows``) and a new solver; returns what was done ("" if nothing).
        The dt bound the true time from above: where the battery pays for a wait and its
        window binds, the solver takes time on paper to shorten it (13.5 kJ short on the
        last wait of a series hybrid). Tangents are exact at the reference, but, lacking
        the time's curvature, slow the SCP: so only where needed (``StopEnergy.
        shortened_matters``), and only near the fixed point (the loop asks from a tight solve)."""
        energy, veh = self.layout.stop_energy, self.vehicle
        slack = energy.cone_slack_s(x, self.layout, segment_times_s(self.grid, v))
        slack = np.where((slack > WAIT_SLACK_S) & ~self.tangent_waits, slack, 0.0)
        # a battery-electric bus draws its auxiliary load from the battery driving or waiting:
        # a cone left slack there (14.7 s on a seeded campaign route) often hides nothing
        new = energy.shortened_matters(x, self.layout, slack, self.grid.stop_nodes, veh.battery_energy_min_j,
                                       max(veh.battery_end_min_j, veh.battery_energy_min_j))
        if not new.any():
            return ""
        self.tangent_waits = self.tangent_waits | new
        prox = self.problem.update.prox_rho
        self.problem = build_scp_problem(self.grid, self.vehicle, self.v_ref, use_numba=self.use_numba,
                                         tangent_waits=self.tangent_waits)
        self.problem.update.prox_rho = prox
        relinearise(self.problem, self.v_ref, use_numba=self.use_numba)
        self.layout = self.problem.layout
        self.solver = self._new_solver()
        stops = self.grid.route.stop_positions_m[new]
        return (f"the time cones were slack before the wait at {', '.join(f'{p:g} m' for p in stops)} "
                f"({float(np.max(slack[new])):.3g} s: a wait shortened on paper); its driving time is counted on "
                f"tangents from here on")

    def _new_solver(self, guess: np.ndarray | None = None) -> ConicSolver | ScreenedSolver:
        """A Clarabel solver of ``self.problem``: screened (from ``guess``, a point near the
        optimum, if given) or of every row."""
        if self._screen:
            return ScreenedSolver(self.problem, guess=guess, **self._settings)
        return ConicSolver(self.problem, **self._settings)

    def release(self) -> None:
        """Free the Clarabel solver (its KKT system and factors dominate the memory) and
        the assembled problems."""
        self.solver = self.problem = None
        self._redrive_solvers = {}

    def _live_solver(self) -> ConicSolver | ScreenedSolver:
        if self.solver is None:
            raise ReleasedError("this ScpSolver was released (run(release=True)); build a new one")
        return self.solver

    def _lacking_time(self) -> str:
        """Which intervals lack time, from the same problem with elastic budgets."""
        elastic = build_scp_problem(self.grid, self.vehicle, self.v_ref, use_numba=self.use_numba, elastic=True)
        sol = ConicSolver(elastic, **FAST_SETTINGS).solve()
        if not sol.solved:
            return "; it stays infeasible with unlimited time, so a limit other than the schedule decides"
        extra = elastic.layout.extra_time_s(sol.x)
        route, grid = self.grid.route, self.grid
        # an interval's own budget, and (where the route has arrive-by times) each such stop
        short = np.flatnonzero((extra > 1e-3 * np.maximum(grid.budget_s, 1.0)) & np.isfinite(route.budget_s))
        parts = [f"{route.interval_name(j)} needs about {grid.budget_s[j] + extra[j]:.1f} s "
                 f"(budget {grid.budget_s[j]:g} s)" for j in short]
        if grid.drive_by_s is not None:
            driven = np.concatenate([[0.0], np.cumsum(sol.x[elastic.layout.dt])])[grid.stop_nodes]
            late = np.where(np.isfinite(grid.drive_by_s), driven - grid.drive_by_s, 0.0)
            by = grid.drive_by_s + route.arrive_by_s - route.arrive_by_driving_s()  # the dwells between back in
            parts += [f"stop {k} ({route.stop_positions_m[k]:g} m) needs about {by[k] + late[k]:.1f} s "
                      f"(arrive_by_s {by[k]:g} s)"
                      for k in np.flatnonzero(late > 1e-3 * np.maximum(np.nan_to_num(grid.drive_by_s), 1.0))]
        if not parts:
            return ""
        more = f" and {len(parts) - 5} more" if len(parts) > 5 else ""
        parts = parts[:5]
        return ("; with this vehicle's battery window and power limits (at this linearisation) "
                + ", ".join(parts) + more)

    def _missing_energy(self) -> str:
        """Where a pack that cannot complete the route runs empty, and how much it lacks:
        the same problem with unlimited time and every lower battery bound free to fall by
        one amount, made as small as it goes (chargers at their power counted; not
        charge-sustaining powertrains). Sets ``self.floor_shortfall`` (position m, kWh
        lacking) for the error."""
        for elastic in (True, False):
            # with unlimited time, Clarabel has called a day with chargers dual infeasible at 8
            # iterations (a ray whose negative cost was lateness of -1e-7 s at 1e3 kJ/s: numerical,
            # not a ray of the problem); the budgets as they are then (they passed check_schedule)
            relaxed = build_scp_problem(self.grid, self.vehicle, self.v_ref, use_numba=self.use_numba, elastic=elastic,
                                        battery_floor="elastic")
            sol = ConicSolver(relaxed, **FAST_SETTINGS).solve()
            if sol.solved:
                break
        if not sol.solved:
            return ""
        veh, grid, lay = self.vehicle, self.grid, relaxed.layout
        e = lay.battery_on_arrival_j(sol.x)
        energy = lay.stop_energy  # each stop's energy at the relaxed optimum (its times, its charges)
        after = e[grid.stop_nodes] - energy.at(sol.x, lay) * 1e3
        low = e[grid.stop_nodes] - (energy.at(sol.x, lay, sources=False) - energy.per_stop_kj
                                    + energy.before_charge_kj) * 1e3  # before a charger's charge
        low = np.where(np.isin(np.arange(after.size), energy.events.charger_stops), low, after)
        floor = np.full(e.size + 2 * after.size, veh.battery_energy_min_j)
        floor[e.size + after.size - 1] = max(veh.battery_end_min_j, veh.battery_energy_min_j)  # the end floor
        level = np.concatenate([e, after, low])
        short = level < floor - 1e-6 * veh.battery_energy_max_j
        if not short.any():
            return ""
        where = np.concatenate([grid.positions_m, grid.positions_m[grid.stop_nodes], grid.positions_m[grid.stop_nodes]])
        first = int(np.flatnonzero(short)[np.argmin(where[short])])  # where it first falls below
        missing = max(float(sol.x[lay.floor_slack]) * 1e3, float(np.max(floor - level)))
        self.floor_shortfall = (float(where[first]), missing / KWH_J)
        return (f"; the battery cannot complete the route: even driving for the least energy it reaches its floor "
                f"at {where[first]:.0f} m and lacks {missing / KWH_J:.2f} kWh by the end "
                f"(start {veh.battery_start_j / KWH_J:g} kWh, floor {max(veh.battery_end_min_j, veh.battery_energy_min_j) / KWH_J:g} kWh)")

    def _fail(self, sol, it: int, history) -> None:
        if sol.infeasible:
            where = "the first convex problem" if it == 1 else f"SCP iteration {it}"
            ref = evaluate_profile(self.grid, self.vehicle, self.v_ref)
            why = f"; the reference itself is not drivable: {ref.reason}" if not ref.drivable else ""
            energy = "" if self.vehicle.charge_sustaining else self._missing_energy()
            error = InfeasibleError(f"{where} is infeasible at this reference speed{why}{energy or self._lacking_time()}")
            error.floor_shortfall = getattr(self, "floor_shortfall", None) if energy else None  # (m, kWh)
            raise error
        raise SolverError(f"SCP iteration {it}: Clarabel stopped with status {sol.status_name}", sol.status_name)
