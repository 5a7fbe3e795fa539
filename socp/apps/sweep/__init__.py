"""Component-sizing sweeps: many vehicles x routes, on every core or on a Dask cluster.

``sweep(params, routes)`` crosses a grid (``{"battery_energy_max_kwh": [0.6, 1.2], ...}``,
keys of the vehicle file in its engineering units) or an explicit list of parameter dicts
with one or more routes (bundled cycle names, bundled line names such as
``example_line``, cycle CSV files, route TOML files, or :class:`model.Route` objects) and
returns one row per case.

Execution
    ``workers=0`` runs in this process; otherwise a process pool (``forkserver`` where the
    platform has it, else ``spawn``: numba and Clarabel are not fork-safe once threads run)
    with ``workers`` processes (default: every core), or ``dask.distributed`` when
    ``scheduler`` is an address, a ``Client`` or ``"local-cluster"``. One task per case, so
    a row is recorded the moment its case finishes; each worker (thread) keeps the
    assembled problem of the last routes it solved and moves to the next vehicle with
    :meth:`ScpSolver.set_vehicle` (a fresh solver when the sparsity pattern changes).
    Tasks are submitted route by route so a worker mostly stays on one route.

Nothing lost
    A case that fails (infeasible schedule, solver failure, invalid vehicle) is a row with
    its status and error. With ``out``, every row is appended to ``out/results.csv`` and
    flushed as it arrives; a sweep started again with the same ``out`` skips the cases
    already there (a case is identified by a hash of its route label and parameters) and
    refuses to mix in results of other settings (ds, base vehicle, SCP tolerances: kept in
    ``out/sweep.json``). A task whose worker dies or that raises outside the case (e.g.
    ``BrokenProcessPool``) is retried once, alone, and then recorded as a failed row. Pool
    workers exit by themselves within a second when the sweep's process is killed.

Scripts that call :func:`sweep` with process workers need the usual
``if __name__ == "__main__":`` guard (the workers re-import the main module).
"""

from __future__ import annotations

import csv
import dataclasses
import difflib
import hashlib
import itertools
import json
import math
import os
import sys
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ...model._toml import unknown_key_error
from ...model import (
    VEHICLE_FILE_KEYS, InputError, Route, Vehicle, bundled_cycles, bundled_lines, cycles_to_route, load_route, load_vehicle,
    make_grid, read_cycle, vehicle_from_mapping,
)

from ...core.api import DEFAULT_DS_M
from ...errors import InfeasibleError, SocpError, SolverError
from ...core.scp import DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS, ScpSolver

RESULT_COLUMNS = [
    "status", "converged", "verified", "fuel_mj", "fuel_l_per_100km", "driving_time_s", "iterations",
    "solve_time_s", "assembly_time_s", "cpu_time_s", "reused", "error",
]
RESULTS_CSV = "results.csv"
RESULTS_PARQUET = "results.parquet"
MANIFEST = "sweep.json"
WORKER_FAILED = "worker failed"  # status of a case whose task failed twice outside the case itself
_ROUTES_PER_WORKER = 2  # assembled problems a worker thread keeps (least recently used dropped)
_FLOAT_COLUMNS = {"fuel_mj", "fuel_l_per_100km", "driving_time_s", "solve_time_s", "assembly_time_s", "cpu_time_s"}
_BOOL_COLUMNS = {"converged", "verified", "reused"}


# ---------------------------------------------------------------------------- cases

@dataclass(frozen=True)
class RouteSpec:
    """What a worker needs to rebuild a route: its label, kind and source."""

    label: str  # as the user wrote it; part of the case key
    kind: str  # "cycle" (bundled name or CSV path), "route" (TOML path) or "object"
    source: object  # absolute path string, bundled cycle name, or a Route
    key: str = ""  # identifies the source for a worker's cache (path, name, or digest of a Route)


@dataclass(frozen=True)
class Task:
    case_id: str
    route: RouteSpec
    params: tuple[tuple[str, float], ...]  # as given, file keys and units
    ds: float
    vehicle: Vehicle  # base vehicle
    eps_mps: float
    max_iterations: int
    reuse: bool = True


def case_key(route_label: str, params: Mapping[str, float]) -> str:
    """Stable identity of a case: route label plus its parameters (order and int/float free)."""
    canon = json.dumps({"route": str(route_label), "params": {k: float(params[k]) for k in sorted(params)}},
                       sort_keys=True)
    return hashlib.sha1(canon.encode()).hexdigest()[:16]


def _check_key(key: str, where: str) -> None:
    if key not in VEHICLE_FILE_KEYS:
        raise unknown_key_error(key, VEHICLE_FILE_KEYS, where)


def _check_value(key: str, value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{where}: {key} values must be finite numbers, got {value!r}")
    return float(value)


def expand_cases(params, where: str = "sweep") -> list[dict[str, float]]:
    """A grid (``key -> list``, crossed in key order) or an explicit list of dicts -> list of dicts."""
    if params is None:
        return [{}]
    if isinstance(params, Mapping):
        keys, values = [], []
        for key, vals in params.items():
            _check_key(key, f"{where} grid")
            if isinstance(vals, (str, bytes)) or not isinstance(vals, Iterable):
                vals = [vals]
            vals = [_check_value(key, v, f"{where} grid") for v in vals]
            if not vals:
                raise InputError(f"{where} grid: {key} has no values")
            keys.append(key)
            values.append(vals)
        cases = [dict(zip(keys, combo)) for combo in itertools.product(*values)]
    elif isinstance(params, Sequence) and not isinstance(params, (str, bytes)):
        cases = []
        for i, case in enumerate(params):
            if not isinstance(case, Mapping):
                raise InputError(f"{where}: case {i} must be a mapping of vehicle parameters, got {case!r}")
            for key in case:
                _check_key(key, f"{where} case {i}")
            cases.append({k: _check_value(k, v, f"{where} case {i}") for k, v in case.items()})
        if not cases:
            raise InputError(f"{where}: the list of cases is empty")
    else:
        raise InputError(f"{where}: parameters must be a grid (dict of lists) or a list of dicts, got {type(params).__name__}")
    return cases


def route_spec(item, base_dir: str | Path | None = None) -> RouteSpec:
    """Classify a route argument: a bundled cycle or line name, a cycle CSV or route TOML
    path (relative paths resolve against ``base_dir``, default: cwd), or a Route."""
    if isinstance(item, RouteSpec):
        return item
    if isinstance(item, Route):
        import pickle

        return RouteSpec(item.name, "object", item, hashlib.sha1(pickle.dumps(item)).hexdigest())
    if not isinstance(item, (str, Path)):
        raise InputError(f"route {item!r}: expected a bundled cycle name, a cycle CSV or route TOML path, or a Route")
    label = str(item)
    if isinstance(item, str) and item in bundled_cycles():
        return RouteSpec(label, "cycle", item, item)
    if isinstance(item, str) and item in bundled_lines():
        path = str(bundled_lines()[item])
        return RouteSpec(label, "route", path, path)
    path = Path(item).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    if not path.exists():
        if path.suffix == "":
            names = list(bundled_cycles()) + list(bundled_lines())
            close = difflib.get_close_matches(label, names, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else f"; bundled cycles and lines: {', '.join(names)}"
            raise InputError(f"route '{label}' is neither a file nor a bundled cycle or line{hint}")
        raise InputError(f"route '{label}': file {path} not found")
    suffix = path.suffix.lower()
    if suffix == ".toml":
        return RouteSpec(label, "route", str(path.resolve()), str(path.resolve()))
    if suffix == ".csv":
        return RouteSpec(label, "cycle", str(path.resolve()), str(path.resolve()))
    raise InputError(f"route '{label}': expected a .toml route or a .csv cycle file")


def _load(spec: RouteSpec):
    """(route, reference speed source or None): cycles use their mean speed as reference."""
    if spec.kind == "object":
        return spec.source, None
    if spec.kind == "route":
        return load_route(spec.source), None
    cycle = read_cycle(bundled_cycles()[spec.source]) if spec.source in bundled_cycles() else read_cycle(spec.source)
    cr = cycles_to_route([cycle])
    return cr.route, cr


def _prepare(spec: RouteSpec, ds: float):
    """Grid and (for cycles) the initial reference, as :func:`filter_cycles` does."""
    route, cr = _load(spec)
    grid = make_grid(route, ds)
    if cr is None:
        return grid, None
    v_ref = cr.reference_at(grid.s_m)
    v_ref[grid.is_stop] = 0.0
    return grid, v_ref


def case_vehicle(base: Vehicle, params: Mapping[str, float]) -> Vehicle:
    """The base vehicle with file-style parameters (engineering units) applied."""
    changes = {}
    for key, value in params.items():
        _check_key(key, "sweep")
        name, factor = VEHICLE_FILE_KEYS[key]
        changes[name] = float(value) * factor
    return base.replace(**changes)


def file_value(vehicle: Vehicle, key: str) -> float:
    name, factor = VEHICLE_FILE_KEYS[key]
    return getattr(vehicle, name) / factor


def _base_vehicle(vehicle) -> Vehicle:
    if vehicle is None:
        return Vehicle()
    if isinstance(vehicle, Vehicle):
        return vehicle
    if isinstance(vehicle, Mapping):
        return vehicle_from_mapping(dict(vehicle), where="sweep vehicle")
    if isinstance(vehicle, (str, Path)):
        return load_vehicle(vehicle)
    raise InputError(f"sweep: vehicle must be a Vehicle, a mapping of file keys or a TOML path, got {vehicle!r}")


# ---------------------------------------------------------------------------- one case (runs in a worker)

class _Entry:
    __slots__ = ("grid", "v_ref", "solver")

    def __init__(self, grid, v_ref):
        self.grid, self.v_ref, self.solver = grid, v_ref, None


_local = threading.local()


def _entry(task: Task) -> _Entry:
    cache = getattr(_local, "routes", None)
    if cache is None:
        cache = _local.routes = OrderedDict()
    key = (task.route.label, task.route.kind, task.route.key, task.ds)
    entry = cache.get(key)
    if entry is None:
        entry = _Entry(*_prepare(task.route, task.ds))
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


# ---------------------------------------------------------------------------- backends

def _inline(tasks: list[Task], record, runner) -> None:
    for task in tasks:
        first = None
        for _ in (1, 2):
            try:
                row = runner(task)
                break
            except Exception as exc:  # noqa: BLE001 - outside the case: retry once, then a row
                if first is not None:
                    row = failed_row(task, f"failed twice: {first}; retry: {type(exc).__name__}: {exc}")
                first = f"{type(exc).__name__}: {exc}"
        record(row)


_started_queue = None


def _watch_parent(pid: int, interval_s: float = 1.0) -> None:
    """Exit when the sweep's process is gone (e.g. SIGKILL): a pool worker would otherwise
    wait for work forever (its parent is the forkserver, so no parent-death signal)."""
    while True:
        time.sleep(interval_s)
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            os._exit(1)
        except PermissionError:  # a different process now has this pid: ours is gone
            os._exit(1)


def _worker_init(queue, parent_pid: int) -> None:
    import signal

    global _started_queue
    _started_queue = queue
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl+C is the parent's to handle
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True, name="socp-parent-watch").start()


def _pool_call(runner, task: Task):
    if _started_queue is not None:
        _started_queue.put(task.case_id)  # synchronous write: survives an abrupt death
    return runner(task)


def mp_context():
    import multiprocessing as mp

    methods = mp.get_all_start_methods()
    if "forkserver" in methods:
        ctx = mp.get_context("forkserver")
        try:
            ctx.set_forkserver_preload(["socp.sweep"])  # workers fork from a server with the imports done
        except Exception:  # noqa: BLE001 - only an optimisation
            pass
        return ctx
    return mp.get_context("spawn")


def _terminate(executor) -> None:
    for proc in list(getattr(executor, "_processes", {}).values() or []):
        try:
            proc.terminate()
        except Exception:  # noqa: BLE001
            pass


def _pool_round(tasks: list[Task], record, runner, workers: int, ctx) -> tuple[list[Task], dict[str, str]]:
    """Run ``tasks`` on a fresh pool. Returns (tasks never started, {case_id: error}) of the
    tasks that did not finish: started ones (suspects) and those that raised."""
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    queue = ctx.SimpleQueue()
    started: set[str] = set()
    failed: dict[str, str] = {}
    finished: set[str] = set()
    broken = None

    def drain():
        while not queue.empty():
            started.add(queue.get())

    executor = ProcessPoolExecutor(max_workers=max(1, min(workers, len(tasks))), mp_context=ctx,
                                   initializer=_worker_init, initargs=(queue, os.getpid()))
    try:
        futures = {executor.submit(_pool_call, runner, t): t for t in tasks}
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            drain()
            for f in done:
                task = futures[f]
                try:
                    row = f.result()
                except BrokenProcessPool as exc:
                    broken = exc
                except Exception as exc:  # noqa: BLE001 - outside the case (e.g. the runner itself)
                    failed[task.case_id] = f"{type(exc).__name__}: {exc}"
                else:
                    finished.add(task.case_id)
                    record(row)
    except BaseException:
        executor.shutdown(wait=False, cancel_futures=True)
        _terminate(executor)
        raise
    executor.shutdown(wait=True)
    drain()
    unfinished = [t for t in tasks if t.case_id not in finished and t.case_id not in failed]
    if broken is not None:
        suspects = [t for t in unfinished if t.case_id in started] or unfinished
        for t in suspects:
            failed[t.case_id] = f"worker process died ({type(broken).__name__}: {broken})"
        ids = {t.case_id for t in suspects}
        unfinished = [t for t in unfinished if t.case_id not in ids]
    return unfinished, failed


def _processes(tasks: list[Task], record, runner, workers: int) -> None:
    ctx = mp_context()
    todo = list(tasks)
    retry: list[tuple[Task, str]] = []
    by_id = {t.case_id: t for t in tasks}
    while todo:
        todo, failed = _pool_round(todo, record, runner, workers, ctx)
        retry += [(by_id[cid], msg) for cid, msg in failed.items()]
    # second attempts one at a time, so a case that kills its worker again takes nobody with it
    for task, first in retry:
        left, failed = _pool_round([task], record, runner, 1, ctx)
        if failed or left:
            again = failed.get(task.case_id, "not run")
            record(failed_row(task, f"failed twice: {first}; retry: {again}"))


def _dask(tasks: list[Task], record, runner, scheduler, workers: int | None) -> None:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as exc:
        raise SocpError("the Dask backend needs dask.distributed, which is not installed: "
                        "pip install \".[distributed]\" (or pip install 'dask[distributed]')") from exc
    cluster = None
    if isinstance(scheduler, Client):
        client, own = scheduler, False
    else:
        own = True
        if scheduler == "local-cluster":
            n = workers or _cores()
            cluster = LocalCluster(n_workers=max(1, min(n, len(tasks))), threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise SocpError(f"cannot reach the Dask scheduler at '{scheduler}': {exc}") from exc
    try:
        import uuid

        token = uuid.uuid4().hex[:8]  # keys unique to this sweep, even on a shared client
        meta = {}
        futures = []
        for t in tasks:
            f = client.submit(runner, t, key=f"socp-case-{t.case_id}-{token}-1", pure=False)
            meta[f.key] = (t, 1)
            futures.append(f)
        ac = as_completed(futures)
        for f in ac:
            task, attempt = meta.pop(f.key)
            try:
                row = f.result()
            except Exception as exc:  # noqa: BLE001 - KilledWorker, lost worker, runner error
                if attempt == 1:
                    g = client.submit(runner, task, key=f"socp-case-{task.case_id}-{token}-2", pure=False)
                    meta[g.key] = (task, 2)
                    ac.add(g)
                else:
                    record(failed_row(task, f"failed twice on the Dask cluster: {type(exc).__name__}: {exc}"))
            else:
                record(row)
            f.release()
    finally:
        if own:
            client.close()
            if cluster is not None:
                cluster.close()


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


# ---------------------------------------------------------------------------- results on disk

def _csv_value(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def _parse(column: str, text: str, params: set[str]):
    if column in ("case_id", "route", "status", "error"):
        return text
    if text == "":
        return None
    if column in params or column in _FLOAT_COLUMNS:
        return float(text)
    if column in _BOOL_COLUMNS:
        return text == "True"
    if column == "iterations":
        return int(text)
    return text


class ResultStore:
    """``out/results.csv``: one row per finished case, appended and flushed as it arrives."""

    def __init__(self, out_dir: str | Path, param_keys: list[str], settings: dict):
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.path = self.dir / RESULTS_CSV
        self._lock = open(self.dir / ".sweep.lock", "a")
        try:
            import fcntl

            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:
            pass
        except OSError:
            self._lock.close()
            raise SocpError(f"{self.dir}: another sweep is writing to this folder") from None
        try:
            self._open(param_keys, settings)
        except BaseException:
            self._lock.close()
            raise

    def _open(self, param_keys: list[str], settings: dict) -> None:
        self._check_manifest(settings)
        existing_cols, rows, clean = self._read()
        params = [k for k in existing_cols if k not in RESULT_COLUMNS and k not in ("case_id", "route")]
        params += [k for k in param_keys if k not in params]
        self.columns = ["case_id", "route"] + params + RESULT_COLUMNS
        self.rows: dict[str, dict] = {}
        for row in rows:
            self.rows[row["case_id"]] = row  # a duplicate (not written by us) keeps the last
        if not clean or existing_cols != self.columns or len(self.rows) != len(rows):
            self._rewrite()
        new = not self.path.exists()
        self._file = open(self.path, "a", newline="")
        self._writer = csv.writer(self._file, lineterminator="\n")
        if new:
            self._writer.writerow(self.columns)
            self._sync()

    def _check_manifest(self, settings: dict) -> None:
        from ...io.report import write_atomic

        path = self.dir / MANIFEST
        if path.exists():
            try:
                old = json.loads(path.read_text())
            except ValueError:
                old = None
            if isinstance(old, dict):
                diff = [k for k in sorted(set(old) | set(settings)) if old.get(k) != settings.get(k)]
                if diff:
                    k = diff[0]
                    was, now = old.get(k), settings.get(k)
                    if isinstance(was, dict) and isinstance(now, dict):
                        sub = next(f for f in sorted(set(was) | set(now)) if was.get(f) != now.get(f))
                        k, was, now = f"{k}.{sub}", was.get(sub), now.get(sub)
                    raise InputError(
                        f"{self.dir} holds results of a sweep with other settings ({k}: {was!r} there, "
                        f"{now!r} now); use another output folder or the same settings")
                return
        write_atomic(path, json.dumps(settings, indent=2, sort_keys=True) + "\n")

    def _read(self) -> tuple[list[str], list[dict], bool]:
        if not self.path.exists():
            return [], [], True
        raw = self.path.read_bytes()
        clean = raw.endswith(b"\n") or raw == b""
        if not clean:  # a row cut off by a kill: drop it, the case runs again
            raw = raw[: raw.rfind(b"\n") + 1]
        lines = raw.decode().splitlines()
        if not lines:
            return [], [], clean
        reader = csv.reader(lines)
        header = next(reader)
        params = {k for k in header if k not in RESULT_COLUMNS and k not in ("case_id", "route")}
        rows = []
        for fields in reader:
            if len(fields) != len(header):
                clean = False
                continue
            try:
                rows.append({c: _parse(c, v, params) for c, v in zip(header, fields)})
            except ValueError:
                clean = False
        return header, rows, clean

    def _rewrite(self) -> None:
        from ...io.report import write_atomic
        import io

        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for row in self.rows.values():
            w.writerow([_csv_value(row.get(c)) for c in self.columns])
        write_atomic(self.path, buf.getvalue())

    def _sync(self) -> None:
        self._file.flush()
        os.fsync(self._file.fileno())

    def append(self, row: dict) -> None:
        self._writer.writerow([_csv_value(row.get(c)) for c in self.columns])
        self._sync()
        self.rows[row["case_id"]] = row

    def close(self) -> None:
        self._file.close()
        self._lock.close()


def write_parquet(rows: list[dict], columns: list[str], path: Path) -> bool:
    """Write the table as Parquet (atomically) when pyarrow is installed; False otherwise."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    from ...io.report import atomic_path

    table = pa.Table.from_pylist([{c: r.get(c) for c in columns} for r in rows])
    fd, tmp = atomic_path(path)
    os.close(fd)
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return True


def as_table(rows: list[dict], columns: list[str], frame: bool | None = None):
    """A pandas DataFrame when pandas is installed (or ``frame=True``), else the list of dicts."""
    if frame is False:
        return rows
    try:
        import pandas as pd
    except ImportError:
        if frame:
            raise
        return rows
    df = pd.DataFrame([{c: r.get(c) for c in columns} for r in rows], columns=columns)
    dtypes = {"iterations": "Int64", "reused": "boolean", "converged": "boolean", "verified": "boolean"}
    return df.astype({c: t for c, t in dtypes.items() if c in df.columns})


# ---------------------------------------------------------------------------- the API

def _progress(total: int, initial: int, enabled: bool):
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, unit="case", desc="sweep", disable=not enabled, file=sys.stderr,
                dynamic_ncols=True, smoothing=0.1)


def sweep(params=None, routes=("braunschweig",), *, ds: float = DEFAULT_DS_M, vehicle=None,
          workers: int | None = None, scheduler=None, out: str | Path | None = None, progress: bool = False,
          reuse: bool = True, eps_mps: float = DEFAULT_EPS_MPS, max_iterations: int = DEFAULT_MAX_ITERATIONS,
          base_dir: str | Path | None = None, on_row: Callable[[dict], None] | None = None,
          frame: bool | None = None, _runner: Callable[[Task], dict] | None = None):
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
    ds : float
        Node spacing in metres.
    vehicle : Vehicle, mapping of file keys, or TOML path
        The base vehicle the parameters modify (default: the bus of DESIGN.md).
    workers : int
        Processes (default: every core); 0 runs in this process. With a Dask scheduler,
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
        ``None``: a pandas DataFrame if pandas is installed, else a list of dicts.

    Returns
    -------
    One row per case of this sweep (route-major, grid order): ``case_id``, ``route``, the
    parameters (base values where a case leaves one out), ``status`` ("optimal", "not
    converged", "not verified", "infeasible", "invalid", "solver error", "error", "worker
    failed"), ``converged``, ``verified``, ``fuel_mj``, ``fuel_l_per_100km``,
    ``driving_time_s``, ``iterations``, ``solve_time_s`` (wall time of the case's assembly or
    ``set_vehicle``, SCP and verification), ``assembly_time_s``, ``cpu_time_s`` (CPU time of
    the whole case in its worker: well below ``solve_time_s`` means the cores are shared),
    ``reused`` (the solver came from ``set_vehicle``), ``error``.
    """
    if not (isinstance(ds, (int, float)) and not isinstance(ds, bool) and ds > 0 and math.isfinite(ds)):
        raise InputError(f"sweep: ds must be a positive number of metres, got {ds!r}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 0):
        raise InputError(f"sweep: workers must be an integer >= 0, got {workers!r}")
    cases = expand_cases(params)
    base = _base_vehicle(vehicle)
    if isinstance(routes, (str, Path, Route, RouteSpec)):
        routes = [routes]
    specs = [route_spec(r, base_dir) for r in routes]
    if not specs:
        raise InputError("sweep: no route given")
    labels = [s.label for s in specs]
    dup = next((lab for lab in labels if labels.count(lab) > 1), None)
    if dup is not None:
        raise InputError(f"sweep: route '{dup}' is listed twice")
    for spec in specs:  # fail on a bad route before any case runs
        _prepare(spec, ds)
    param_keys = list(dict.fromkeys(k for c in cases for k in c))

    tasks: list[Task] = []
    seen: dict[str, dict] = {}
    for spec in specs:
        for c in cases:
            cid = case_key(spec.label, c)
            if cid in seen:
                raise InputError(f"sweep: case {c} on route '{spec.label}' is listed twice")
            seen[cid] = c
            tasks.append(Task(cid, spec, tuple(c.items()), float(ds), base, float(eps_mps), int(max_iterations),
                              bool(reuse)))
    fill = {k: file_value(base, k) for k in param_keys}

    store = None
    if out is not None:
        settings = {"format": 1, "ds_m": float(ds), "eps_mps": float(eps_mps), "max_iterations": int(max_iterations),
                    "vehicle": dataclasses.asdict(base)}
        store = ResultStore(out, param_keys, settings)
    columns = store.columns if store else ["case_id", "route"] + param_keys + RESULT_COLUMNS
    done = {t.case_id: store.rows[t.case_id] for t in tasks if store and t.case_id in store.rows}
    todo = [t for t in tasks if t.case_id not in done]
    rows: dict[str, dict] = dict(done)
    n_failed = sum(1 for r in done.values() if r.get("status") != "optimal")
    bar = _progress(len(tasks), len(done), progress)
    if n_failed:
        bar.set_postfix(failed=n_failed, refresh=False)
    runner = _runner or run_case

    def record(row: dict) -> None:
        nonlocal n_failed
        for k in param_keys:  # a parameter this case leaves out holds the base value it used
            if row.get(k) is None:
                row[k] = fill[k]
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
                _dask(todo, record, runner, scheduler, workers)
            elif workers == 0:
                _inline(todo, record, runner)
            else:
                _processes(todo, record, runner, workers or _cores())
    finally:
        bar.close()
        if store is not None:
            store.close()
    table = []
    for t in tasks:
        row = dict(rows[t.case_id])
        for k in param_keys:
            if row.get(k) is None:
                row[k] = fill[k]
        table.append(row)
    if store is not None:
        write_parquet(table, columns, store.dir / RESULTS_PARQUET)
    return as_table(table, columns, frame)


__all__ = ["RESULT_COLUMNS", "ResultStore", "RouteSpec", "Task", "case_key", "case_vehicle", "expand_cases",
           "route_spec", "run_case", "sweep"]
