"""Component-sizing sweeps: many vehicles x routes, on every core or on a Dask cluster.

``sweep(params, routes)`` crosses a grid (``{"battery_energy_max_kwh": [0.6, 1.2], ...}``,
keys of the vehicle file in its engineering units) or an explicit list of parameter dicts
with one or more routes (bundled cycle names, bundled line names such as
``example_line``, cycle CSV files, route TOML files, or :class:`model.Route` objects) and
returns one row per case.

Execution
    ``workers=0`` runs in this process, and so does a sweep of a single case (a pool would
    only add its start to it); otherwise a process pool (``forkserver`` where the
    platform has it, else ``spawn``: numba and Clarabel are not fork-safe once threads run)
    with ``workers`` processes (default: every core), or ``dask.distributed`` when
    ``scheduler`` is an address, a ``Client`` or ``"local-cluster"``. One task per case, so
    a row is recorded the moment its case finishes; each worker (thread) keeps the
    assembled problem of the last routes it solved and moves to the next vehicle with
    :meth:`ScpSolver.set_vehicle` (a fresh solver when the sparsity pattern changes), and
    the solver of the exact re-drive likewise. On the process pool one case per worker is
    in flight, and a worker that finishes takes the pending case with the best start among
    all finished cases, whichever worker finished them (:class:`.order.Planner`: the
    parallelogram of three neighbours, else a line through two, else a neighbour; those
    optima go with the task, and each row brings its optimum back). In this process the
    same rule gives the order; Dask gets every task at once, in that order.

Nothing lost
    A case that fails (infeasible schedule, solver failure, invalid vehicle) is a row with
    its status and error. With ``out``, every row is appended to ``out/results.csv`` and
    flushed as it arrives; a sweep started again with the same ``out`` skips the cases
    already there (a case is identified by a hash of its route label and parameters) and
    refuses to mix in results of other settings (ds, base vehicle, SCP tolerances: kept in
    ``out/sweep.json``, with a record of each invocation) or of a route file that changed (a
    day's: also a trip's route, cycle or stops file or the vehicle file it names).
    A task whose worker dies or that raises outside the case (e.g. ``BrokenProcessPool``)
    is retried once, alone, and then recorded as a failed row. Pool workers exit by
    themselves within a second when the sweep's process is killed; on Ctrl+C (or SIGTERM)
    they are ended at once.

Scripts that call :func:`sweep` with process workers need the usual
``if __name__ == "__main__":`` guard (the workers re-import the main module).

Start-up: the sweep's own process never solves, so it imports no solver (numba, Clarabel,
scipy: the workers do); where the pool forks from a forkserver, that server (which loads the
solver and numba's cached kernels once, ``_preload.py``) is started first, so that its
start overlaps this process reading and checking the input. Cases run next to finished
ones (:mod:`.order`), the table stays in grid order.

Modules: :mod:`.cases` (what a case is, the sweep file), :mod:`.order` (the order cases
run in and the optima each starts from), :mod:`.worker` (one case in a worker; :mod:`.runner` names it for the pool),
:mod:`.backends` (where cases run), :mod:`.store` (results on disk and the table).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Callable
from pathlib import Path

from ...model import InputError, bundled_cycles, load_vehicle

from ...defaults import DEFAULT_DS_M, DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS
from ..pool import start_forkserver
from .backends import cores, run_dask, run_inline, run_processes
from .cases import (
    CHARGER_KW, RESULT_COLUMNS, VEHICLE_FILE, RouteSpec, Task, base_vehicle, case_key, case_vehicle, day_files,
    expand_cases, file_value, load_day_of, load_sweep_file, parameter_keys, prepare, resolve_vehicle_file, route_spec, route_specs,
)
from .runner import run_task
from .store import RESULTS_CSV, RESULTS_PARQUET, ResultStore, SweepTable, as_records, as_table, write_parquet


def __getattr__(name: str):
    # the solver is imported where a case is solved (a worker, or workers=0), not by the
    # sweep's own process: ``run_case`` is looked up on first use
    if name == "run_case":
        from .worker import run_case

        return run_case
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class _NoBar:
    """The progress bar when none is shown."""

    def set_postfix(self, **_) -> None:
        pass

    def update(self, _=1) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, initial: int, enabled: bool):
    if not enabled:  # tqdm.auto costs its import (and a look for IPython) for nothing
        return _NoBar()
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, unit="case", desc="sweep", file=sys.stderr,
                dynamic_ncols=True, smoothing=0.1)


def _run_record(specs: list[RouteSpec], base, started_by: dict | None) -> dict:
    """What this invocation is made of, for ``sweep.json``: versions, route files with their
    SHA-256 (a Route object by the digest of its contents; a day file with the files it
    names), the base vehicle in file units."""
    import datetime

    from ...io.provenance import file_record, produced_by, vehicle_file_values

    routes = []
    for spec in specs:
        if spec.kind == "object":
            routes.append({"label": spec.label, "file": None, "object_digest": spec.key})
        else:
            path = bundled_cycles().get(spec.source, spec.source) if spec.kind == "cycle" else spec.source
            routes.append(file_record(path, label=spec.label))
            if spec.kind == "day":  # its rows depend on the files it names as much as on its own text
                routes[-1]["files"] = [file_record(f) for f in day_files(spec.source)]
    record = produced_by(None, started=datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                         routes=routes, vehicle=vehicle_file_values(base))
    record.update(started_by or {})
    return record


def _prices(cost):
    """The sweep's ``cost`` table as prices (None: no energy cost column)."""
    if cost is None:
        return None
    from ..sizing.costs import Prices

    if isinstance(cost, Prices):
        return cost
    if not isinstance(cost, dict):
        raise InputError(f"sweep: cost must be a table of prices, got {cost!r}")
    return Prices.from_mapping(dict(cost), "sweep [cost]")


def check_energy_prices(prices, vehicle, where: str) -> None:
    """Every energy price this vehicle's powertrain needs is given."""
    from ..sizing.costs import energy_prices

    for key, why in energy_prices(vehicle):
        prices.required(key, why, where)


def sweep(params=None, routes=("braunschweig",), *, days=(), cost=None, min_charger: bool = False,
          ds: float = DEFAULT_DS_M, vehicle=None,
          workers: int | None = None, scheduler=None, out: str | Path | None = None, progress: bool = False,
          reuse: bool = True, eps_mps: float = DEFAULT_EPS_MPS, max_iterations: int = DEFAULT_MAX_ITERATIONS,
          base_dir: str | Path | None = None, on_row: Callable[[dict], None] | None = None,
          frame: bool | None = None, started_by: dict | None = None, _runner: Callable[[Task], dict] | None = None):
    """Solve every vehicle of ``params`` on every route; one row per case.

    Parameters
    ----------
    params : dict of lists, or list of dicts
        Vehicle parameters with the keys (and engineering units) of the vehicle file, e.g.
        ``{"battery_energy_max_kwh": [0.6, 1.2], "egu_power_max_kw": [140, 180]}`` (crossed)
        or ``[{"mass_kg": 14000}, {"mass_kg": 16000}]``. Unknown keys raise
        :class:`InputError` naming the closest key.
    routes : str, Path, Route, or a list of them
        Bundled cycle names (``socp cycles``) or line names (``example_line``), cycle CSV
        files, route TOML files. Cycles
        become routes with :func:`model.cycles_to_route` and start SCP from their mean speed.
        ``params`` may also hold ``vehicle`` (vehicle files, each with its own parameters:
        powertrains compared) and, for days, ``charger_kw`` (every charger of the day at it).
    days : str, Path or a list of them
        Day files (``socp day``): each case of a day is the day solved as one route
        (:func:`socp.apps.day.solve_day`); its row has the day's ``grid_energy_kwh``,
        ``battery_energy_used_kwh``, ``battery_energy_lowest_kwh`` and ``distance_m``. A
        day's base vehicle is its own, unless ``vehicle`` is given.
    cost : dict
        Energy prices (``fuel_eur_per_l``, ``hydrogen_eur_per_kg``,
        ``electricity_eur_per_kwh``; as ``socp size``'s ``[cost]``): each row's
        ``energy_cost_eur_per_100km`` at them, comparable across powertrains.
    min_charger : bool
        Each day's smallest common charger power too (``min_charger_kw``).
    ds : float
        Node spacing in metres.
    vehicle : Vehicle, mapping of file keys, or TOML path
        The base vehicle the parameters modify (default: the default bus, ``Vehicle()``).
    workers : int
        Processes (default: every core); 0 runs in this process (as a sweep of one case
        does, whatever ``workers``). With a Dask scheduler,
        the number of workers of ``"local-cluster"``.
    scheduler : str or dask.distributed.Client
        A Dask scheduler address, a ``Client``, or ``"local-cluster"`` (started here).
    out : path
        Folder for ``results.csv`` (appended as cases finish; a restart skips finished
        cases), ``results.parquet`` (at the end, with pyarrow) and ``sweep.json``.
    progress : bool
        Show a tqdm bar (cases done, failed, rate) on stderr.
    reuse : bool
        Move a worker's assembled problem to the next vehicle with ``set_vehicle``
        (default) instead of assembling a fresh solver per case.
    base_dir : path
        Relative route paths resolve against it (default: the current folder).
    on_row : callable
        Called in this process with every new row as it is recorded.
    frame : bool
        ``True``: a pandas DataFrame (pandas needed); else the :class:`SweepTable`.
    started_by : dict
        Added to this invocation's record in ``out/sweep.json`` (``socp sweep``: its command
        line and the sweep file with its SHA-256).

    Returns
    -------
    SweepTable
        The same type whatever is installed: a list of dicts that knows its ``columns``
        (``to_frame()``: a pandas DataFrame).
    One row per case of this sweep (route-major, grid order): ``case_id``, ``route``, the
    parameters (base values where a case leaves one out), ``status`` ("optimal", "not
    converged", "not verified", "infeasible", "invalid", "solver error", "error", "worker
    failed"), ``converged``, ``verified``, ``powertrain``, ``distance_m``, the energy
    columns (``fuel_mj``, ``fuel_l_per_100km``, ``hydrogen_kg``, ``battery_energy_used_kwh``,
    ``electricity_kwh``, ``grid_energy_kwh``, ``battery_energy_lowest_kwh`` where the
    powertrain or the day has them), ``energy_kwh_per_km``, ``energy_cost_eur_per_100km``
    (with ``cost``), ``min_charger_kw`` (with ``min_charger``), ``driving_time_s``, ``iterations``, ``solve_time_s`` (wall time of the case's assembly or
    ``set_vehicle``, SCP and verification), ``assembly_time_s``, ``cpu_time_s`` (CPU time of
    the whole case in its worker: well below ``solve_time_s`` means the cores are shared),
    ``reused`` (the solver came from ``set_vehicle``), ``error``.
    """
    if not (isinstance(ds, (int, float)) and not isinstance(ds, bool) and ds > 0 and math.isfinite(ds)):
        raise InputError(f"sweep: ds must be a positive number of metres, got {ds!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 0):
        raise InputError(f"sweep: workers must be an integer >= 0, got {workers!r}")
    if out is not None:
        from ...io.out_dir import check_out_dir

        check_out_dir(out, writes="sweep")
    cases = expand_cases(params)
    base = base_vehicle(vehicle)
    specs = route_specs(routes, days, base_dir, "sweep")
    # a single case gains nothing from a pool (one worker, no parallel work) and costs about
    # 0.5 s more CPU there than here (forkserver, worker, resource tracker; bench/bench_sweep_peer.py)
    inline = scheduler is None and (workers == 0 or (_runner is None and len(cases) * len(specs) <= 1))
    if scheduler is None and not inline:  # its preload (imports, kernels) runs while this process checks the input
        start_forkserver()
    for spec in specs:  # fail on a bad route before any case runs
        prepare(spec, ds)
    param_keys = parameter_keys(cases)
    prices = _prices(cost)
    vehicles: dict = {}  # a grid's vehicle files, each read once

    def task_vehicle(spec: RouteSpec, case: dict):
        if VEHICLE_FILE in case:
            name = case[VEHICLE_FILE]
            if name not in vehicles:
                vehicles[name] = load_vehicle(resolve_vehicle_file(name, base_dir))
            return vehicles[name]
        if spec.kind == "day" and vehicle is None:
            return load_day_of(spec).vehicle or base
        return base

    tasks: list[Task] = []
    seen: dict[str, dict] = {}
    for spec in specs:
        for c in cases:
            cid = case_key(spec.label, c)
            if cid in seen:
                raise InputError(f"sweep: case {c} on route '{spec.label}' is listed twice")
            if CHARGER_KW in c and spec.kind != "day":
                raise InputError(f"sweep: charger_kw is the power of a day's chargers; '{spec.label}' is no day "
                                 f"(days = [...])")
            seen[cid] = c
            veh = task_vehicle(spec, c)
            if prices is not None:
                check_energy_prices(prices, veh, "sweep [cost]")
            tasks.append(Task(cid, spec, tuple(c.items()), float(ds), veh, float(eps_mps), int(max_iterations),
                              bool(reuse), prices, bool(min_charger)))
    task_of = {t.case_id: t for t in tasks}

    store = None
    if out is not None:
        settings = {"format": 1, "ds_m": float(ds), "eps_mps": float(eps_mps), "max_iterations": int(max_iterations),
                    "vehicle": dataclasses.asdict(base)}
        if prices is not None:  # only where given: a folder of a sweep without them resumes as before
            settings["cost"] = dataclasses.asdict(prices)
        if min_charger:
            settings["min_charger"] = True
        store = ResultStore(out, param_keys, settings, run=_run_record(specs, base, started_by))
    columns = store.columns if store else ["case_id", "route"] + param_keys + RESULT_COLUMNS
    done = {t.case_id: store.rows[t.case_id] for t in tasks if store and t.case_id in store.rows}
    todo = [t for t in tasks if t.case_id not in done]  # the backends run them as order.Planner says
    rows: dict[str, dict] = dict(done)
    n_failed = sum(1 for r in done.values() if r.get("status") != "optimal")
    bar = _progress(len(tasks), len(done), progress)
    if n_failed:
        bar.set_postfix(failed=n_failed, refresh=False)
    if _runner is not None:
        runner = _runner
    elif inline:
        from .worker import run_case as runner
    else:
        runner = run_task

    def filled(row: dict) -> dict:
        task = task_of.get(row["case_id"])
        for k in param_keys:  # a parameter this case leaves out holds the base value it used
            if row.get(k) is None and task is not None:
                row[k] = file_value(task.vehicle, k)
        return row

    def record(row: dict) -> None:
        nonlocal n_failed
        filled(row)
        if store is not None:
            store.append(row)
        rows[row["case_id"]] = row
        if row.get("status") != "optimal":
            n_failed += 1
        bar.set_postfix(failed=n_failed, refresh=False)
        bar.update(1)
        if on_row is not None:
            on_row(row)

    try:
        if todo:
            if scheduler is not None:
                run_dask(todo, record, runner, scheduler, workers)
            elif inline:
                run_inline(todo, record, runner)
            else:
                run_processes(todo, record, runner, workers or cores())
    finally:
        bar.close()
        if store is not None:
            store.close()
    table = [filled(dict(rows[t.case_id])) for t in tasks]
    if store is not None:
        write_parquet(table, columns, store.dir / RESULTS_PARQUET)
    return as_table(table, columns, frame)


__all__ = [
    "RESULTS_CSV", "RESULTS_PARQUET", "RESULT_COLUMNS", "ResultStore", "RouteSpec", "SweepTable", "Task", "as_records",
    "case_key",
    "case_vehicle", "expand_cases", "load_sweep_file", "parameter_keys", "route_spec", "run_case", "sweep",
]
