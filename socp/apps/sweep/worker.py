"""One case, as a worker runs it: rebuild (or reuse) the route's grid and solver, move the
solver to the case's vehicle, solve, and return the row. A failure of the case is its row;
:func:`run_case` never raises for it."""

from __future__ import annotations

import threading
import time
from collections import OrderedDict

from ...model import InputError, Vehicle

from ...core.scp import ScpSolver
from ...errors import InfeasibleError, SolverError
from .cases import RESULT_COLUMNS, Task, case_vehicle, prepare

WORKER_FAILED = "worker failed"  # status of a case whose task failed twice outside the case itself
_ROUTES_PER_WORKER = 2  # assembled problems a worker thread keeps (least recently used dropped)


class _Entry:
    """A route prepared in this worker thread: its grid, initial reference and last solver."""

    __slots__ = ("grid", "v_ref", "solver")

    def __init__(self, grid, v_ref):
        self.grid, self.v_ref, self.solver = grid, v_ref, None


_local = threading.local()  # one cache per thread: a Dask worker may run cases in several


def _entry(task: Task) -> _Entry:
    cache = getattr(_local, "routes", None)
    if cache is None:
        cache = _local.routes = OrderedDict()
    key = (task.route.label, task.route.kind, task.route.key, task.ds)
    entry = cache.get(key)
    if entry is None:
        entry = _Entry(*prepare(task.route, task.ds))
        cache[key] = entry
    cache.move_to_end(key)
    while len(cache) > _ROUTES_PER_WORKER:
        cache.popitem(last=False)
    return entry


def _solver(entry: _Entry, vehicle: Vehicle, reuse: bool) -> tuple[ScpSolver, bool]:
    if reuse and entry.solver is not None:
        try:
            entry.solver.set_vehicle(vehicle, v_ref=entry.v_ref)
            return entry.solver, True
        except InputError:
            raise
        except ValueError:  # the sparsity pattern changed: assemble afresh
            entry.solver = None
    solver = ScpSolver(entry.grid, vehicle, v_ref=entry.v_ref)
    if reuse:
        entry.solver = solver
    return solver, False


def _blank_row(task: Task) -> dict:
    row = {"case_id": task.case_id, "route": task.route.label}
    row.update(dict(task.params))
    row.update({c: None for c in RESULT_COLUMNS})
    row["error"] = ""
    return row


def run_case(task: Task) -> dict:
    """Solve one case; never raises for a failure of the case itself (it becomes the row)."""
    start, cpu = time.perf_counter(), time.process_time()
    row = _blank_row(task)
    entry = None
    try:
        vehicle = case_vehicle(task.vehicle, dict(task.params))
        entry = _entry(task)
        solver, reused = _solver(entry, vehicle, task.reuse)
        row["reused"] = reused
        row["assembly_time_s"] = solver.assembly_time_s
        result = solver.run(eps_mps=task.eps_mps, max_iterations=task.max_iterations)
        s = result.summary(reference=False)  # the row holds the optimum only
        row.update(
            status=result.status, converged=bool(result.converged), verified=bool(result.verified),
            fuel_mj=s.get("fuel_mj"), fuel_l_per_100km=s.get("fuel_l_per_100km"),
            driving_time_s=s.get("driving_time_s"), iterations=result.iterations, solve_time_s=result.solve_time_s,
        )
        if not result.ok:
            row["error"] = "; ".join([f"result {result.status}"] + list(result.notes))
        row["cpu_time_s"] = time.process_time() - cpu
        return row
    except Exception as exc:  # noqa: BLE001 - a failed case is a row, never the end of the sweep
        if entry is not None and not isinstance(exc, InfeasibleError):
            entry.solver = None  # do not reuse a solver that just failed in an unexpected way
        status = ("infeasible" if isinstance(exc, InfeasibleError) else "invalid" if isinstance(exc, InputError)
                  else "solver error" if isinstance(exc, SolverError) else "error")
        row.update(status=status, converged=False, verified=False, solve_time_s=time.perf_counter() - start,
                   cpu_time_s=time.process_time() - cpu, error=f"{type(exc).__name__}: {exc}")
        return row


def failed_row(task: Task, message: str) -> dict:
    row = _blank_row(task)
    row.update(status=WORKER_FAILED, converged=False, verified=False, error=message)
    return row


__all__ = ["WORKER_FAILED", "failed_row", "run_case"]
