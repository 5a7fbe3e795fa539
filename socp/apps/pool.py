"""Where an application's solves run in parallel: local worker processes or a Dask cluster.
The one home of both for the sweep (``sweep/backends.py``) and the sizing
(``sizing/routes.py``).

Local processes start by ``forkserver`` where the platform has it, else ``spawn`` (numba and
Clarabel are not fork-safe once threads run); the forkserver preloads the package's imports
and numba's kernels (``sweep/_preload.py``) once, so that every worker forks with them
ready. A worker ignores Ctrl+C (the parent's to handle) and exits by itself within a second
when the parent is gone (its parent is the forkserver: no parent-death signal).
"""

from __future__ import annotations

import os
import threading
import time

from ..errors import SocpError
from ..io.machine import cores  # noqa: F401 - the pools' count, imported from here by their users

PRELOAD = __package__ + ".sweep._preload"  # what the forkserver imports before it forks

_started_queue = None  # in a pool worker: where it says which task it starts


def _watch_parent(pid: int, interval_s: float = 1.0) -> None:
    while True:
        time.sleep(interval_s)
        try:
            os.kill(pid, 0)
        except (ProcessLookupError, PermissionError):  # gone, or its pid now belongs to another user
            os._exit(1)


def worker_init(queue, parent_pid: int) -> None:
    """A pool worker's initializer: Ctrl+C ignored, exit with the parent, ``queue`` (or
    None) where :func:`say_started` writes."""
    import signal

    global _started_queue
    _started_queue = queue
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True, name="socp-parent-watch").start()


def say_started(task_id: str) -> None:
    """In a pool worker: record that ``task_id`` starts (synchronous: survives an abrupt death)."""
    if _started_queue is not None:
        _started_queue.put(task_id)


def mp_context():
    """The multiprocessing context of every pool: forkserver (preloaded) or spawn."""
    import multiprocessing as mp

    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        try:
            ctx.set_forkserver_preload([PRELOAD])
        except Exception:  # noqa: BLE001 - only an optimisation
            pass
        return ctx
    return mp.get_context("spawn")


def start_forkserver() -> None:
    """Start the forkserver now, where pools use one: its preload (the imports and kernels a
    worker needs, about as long as a case) then runs beside this process's own work (reading
    and checking the input) instead of after it. Returns at once; the first worker waits for
    it. Only an optimisation: a failure leaves the start to the pool, as before."""
    if mp_context().get_start_method() != "forkserver":
        return
    from multiprocessing import forkserver

    try:
        forkserver.ensure_running()
    except Exception:  # noqa: BLE001 - only an optimisation
        pass


def process_pool(workers: int, queue=None):
    """A ``ProcessPoolExecutor`` of ``workers`` processes with :func:`worker_init`."""
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, mp_context=mp_context(), initializer=worker_init,
                               initargs=(queue, os.getpid()))


def stop_pool(executor) -> None:
    """Cancel the tasks not started and end the workers now (Ctrl+C, SIGTERM): the
    executor's own shutdown would wait for the running ones."""
    procs = list((getattr(executor, "_processes", None) or {}).values())  # shutdown forgets them
    executor.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        try:
            proc.terminate()
        except Exception:  # noqa: BLE001 - already gone
            pass
    for proc in procs:
        proc.join(timeout=5)


class DaskClient:
    """A Dask client for ``scheduler`` (an address, a ``Client`` or ``"local-cluster"``,
    started here with ``n_workers`` single-threaded processes); closes what it started."""

    def __init__(self, scheduler, n_workers: int):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError as exc:
            raise SocpError("the Dask backend needs dask.distributed, which is not installed: "
                            "pip install \".[distributed]\" (or pip install 'dask[distributed]')") from exc
        self.cluster, self.own = None, not isinstance(scheduler, Client)
        if not self.own:
            self.client = scheduler
        elif scheduler == "local-cluster":
            self.cluster = LocalCluster(n_workers=max(1, n_workers), threads_per_worker=1, processes=True,
                                        dashboard_address=None)
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(scheduler, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise SocpError(f"cannot reach the Dask scheduler at '{scheduler}': {exc}") from exc

    def close(self) -> None:
        if self.own:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()


__all__ = ["DaskClient", "PRELOAD", "cores", "mp_context", "process_pool", "say_started", "start_forkserver", "stop_pool",
           "worker_init"]
