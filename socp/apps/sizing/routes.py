"""Where a sizing's route solves run: in this process, on local processes, or on a Dask
cluster, all routes of one evaluation at once.

Each route keeps its own place: route ``i`` always goes to the same worker process (or Dask
worker, where it can), whose cached solver of that route moves to the next size with
``ScpSolver.set_vehicle``; the warm start (a nearby size's optimum speed; none for a day,
whose worker starts it from its trips driven alone) travels with the job, so a job that
lands elsewhere is only slower. One job at a time runs in this process. A failure of the solve is the job's
answer, never an exception: the optimiser treats the size as not feasible.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ...model import InputError, Vehicle

from ...errors import InfeasibleError, SocpError, SolverError, WorkerLost
from ..pool import DaskClient, cores, process_pool, stop_pool
from ..sweep.cases import RouteSpec
from ..sweep.worker import solve_on_route

# the figures of a route's answer (Result.summary keys), where the powertrain has them
FIGURES = ("distance_m", "fuel_mj", "fuel_l_per_100km", "hydrogen_kg", "battery_energy_used_kwh", "electricity_kwh",
           "cost_eur", "driving_time_s", "grid_energy_kwh", "charger_power_kw", "energy_kwh_per_km")


@dataclass(frozen=True)
class RouteJob:
    """One route at one size, as it is sent (pickled) to a worker."""

    index: int  # of the route in the sizing: which worker keeps it
    route: RouteSpec
    ds: float
    vehicle: Vehicle
    v_start: np.ndarray | None  # m/s per node: the route's last optimum, or None (automatic)
    gradient: bool  # also the sensitivities (an optimiser step; not the figure's points)
    eps_mps: float
    max_iterations: int


def solve_job(job: RouteJob) -> dict:
    """Solve one route; a failed solve is the answer (``ok`` False with ``error``)."""
    cpu = time.process_time()
    out = {"index": job.index, "route": job.route.label, "ok": False, "status": None, "iterations": 0, "error": ""}
    # the sizes a sizing chooses; a day's sized charger: the energy a kW more saves (computed
    # beside the exact re-drive)
    sized = ("per_battery_scale", "per_generator_scale") + (
        ("per_common_charger_kw", "charger_kw_per_battery_scale") if job.route.chargers is not None else ())
    try:
        result = solve_on_route(job.route, job.ds, job.vehicle, job.v_start, eps_mps=job.eps_mps,
                                max_iterations=job.max_iterations, sensitivities=sized if job.gradient else None)
    except (InfeasibleError, InputError, SolverError) as exc:
        out.update(status="infeasible" if isinstance(exc, InfeasibleError) else "invalid" if isinstance(
            exc, InputError) else "solver error", error=f"{type(exc).__name__}: {exc}",
            cpu_time_s=time.process_time() - cpu)
        return out
    summary = result.summary(reference=False, sensitivities=False)
    out.update(ok=result.ok, status=result.status, converged=bool(result.converged), verified=bool(result.verified),
               iterations=result.iterations, solve_time_s=result.solve_time_s,
               figures={k: summary[k] for k in FIGURES if k in summary})
    if result.ok:
        out["v_mps"] = result.speed_mps.copy()
        if job.gradient:
            sens = result.sensitivities_of(sized).as_dict()
            out["sensitivities"] = {k: v for k, v in sens.items() if k in sized}
    else:
        out["error"] = "; ".join([f"result {result.status}"] + list(result.notes))
    out["cpu_time_s"] = time.process_time() - cpu  # of the solve and its sensitivities, in the worker
    return out


class InlineRoutes:
    """Every route in this process, one after the other (``workers=0``)."""

    slots = 1  # jobs it runs at once

    def map(self, jobs: list[RouteJob]) -> list[dict]:
        return [solve_job(job) for job in jobs]

    def close(self, abort: bool = False) -> None:
        pass


class ProcessRoutes:
    """One single-process pool per worker; job ``i`` always on pool ``i % workers`` (route
    ``i`` of an evaluation; a second size of a batch on the next pools)."""

    def __init__(self, n_routes: int, workers: int):
        self.pools = [process_pool(1) for _ in range(max(1, min(workers, n_routes)))]
        self.slots = len(self.pools)

    def map(self, jobs: list[RouteJob]) -> list[dict]:
        from concurrent.futures.process import BrokenProcessPool

        futures = [self.pools[job.index % len(self.pools)].submit(solve_job, job) for job in jobs]
        try:
            return [f.result() for f in futures]
        except BrokenProcessPool as exc:
            raise WorkerLost(f"a sizing worker process died ({exc}); run again, or in this process to see why") from None

    def close(self, abort: bool = False) -> None:
        for pool in self.pools:
            if abort:
                stop_pool(pool)
            else:
                pool.shutdown(wait=True)


class DaskRoutes:
    """On a Dask cluster: route ``i`` asked of worker ``i % n`` (any other if it is gone)."""

    def __init__(self, scheduler, n_routes: int, workers: int | None):
        self.dask = DaskClient(scheduler, min(workers or cores(), n_routes))
        self.client = self.dask.client
        self.workers = sorted(self.client.scheduler_info()["workers"])
        self.slots = max(1, len(self.workers))

    def map(self, jobs: list[RouteJob]) -> list[dict]:
        futures = [self.client.submit(solve_job, job, pure=False, allow_other_workers=True,
                                      workers=[self.workers[job.index % len(self.workers)]] if self.workers else None)
                   for job in jobs]
        try:
            return self.client.gather(futures)
        except Exception as exc:  # noqa: BLE001 - a lost worker, KilledWorker: the sizing cannot go on
            raise SocpError(f"a route solve failed on the Dask cluster: {type(exc).__name__}: {exc}") from exc

    def close(self, abort: bool = False) -> None:
        self.dask.close()


def route_runner(n_routes: int, workers: int | None, scheduler, jobs: int | None = None):
    """Inline for ``workers=0`` or one job at a time (a worker process would only add its start
    and its own imports to a solve this process can run), else processes or Dask, for up to
    ``jobs`` route solves at once (default: one per route)."""
    jobs = n_routes if jobs is None else jobs
    if scheduler is not None:
        return DaskRoutes(scheduler, jobs, workers)
    if workers == 0 or jobs == 1:
        return InlineRoutes()
    return ProcessRoutes(jobs, workers or cores())


__all__ = ["DaskRoutes", "InlineRoutes", "ProcessRoutes", "RouteJob", "route_runner", "solve_job"]
