"""Where the cases run: in this process, on a local process pool, or on a Dask cluster.

Each backend takes the tasks, a ``record(row)`` callback (called in this process, once per
task) and the ``runner`` (:func:`run_case`, or a stand-in in tests). A task that raises
outside its case or whose worker dies is tried once more, then recorded as a
:func:`failed_row`.
"""

from __future__ import annotations

from collections import deque

from ..pool import DaskClient, cores, mp_context, process_pool, say_started, stop_pool
from .cases import Task, failed_row


def run_inline(tasks: list[Task], record, runner) -> None:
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


def _pool_call(runner, task: Task):
    say_started(task.case_id)
    return runner(task)


def _lanes(tasks: list[Task], n: int) -> list[deque]:
    """``tasks`` (route-major, grid order) cut into ``n`` contiguous runs, one per worker."""
    size = -(-len(tasks) // n)
    return [deque(tasks[i:i + size]) for i in range(0, len(tasks), size)]


def _next_task(lanes: list[deque], lane: int) -> Task | None:
    """The next case of ``lane``; when it has none left, the last case of the lane with the
    most left (a neighbour of the one before it, far from where that lane's worker is)."""
    if lanes[lane]:
        return lanes[lane].popleft()
    other = max(lanes, key=len)
    return other.pop() if other else None


def _pool_round(tasks: list[Task], record, runner, workers: int, ctx) -> tuple[list[Task], dict[str, str]]:
    """Run ``tasks`` on a fresh pool. Returns (tasks never started, {case_id: error}) of the
    tasks that did not finish: started ones (suspects) and those that raised.

    Each worker walks its own contiguous run of the cases (a lane): one case per worker is
    in flight, and a lane's next case is submitted when its last one returns, so that the
    worker that just finished (the only one idle) takes it, and its warm starts come from
    the neighbours it solved itself. A worker whose lane is done takes cases from the end
    of the longest one."""
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool

    queue = ctx.SimpleQueue()
    started: set[str] = set()
    failed: dict[str, str] = {}
    finished: set[str] = set()
    broken = None

    def drain():
        while not queue.empty():
            started.add(queue.get())

    n = max(1, min(workers, len(tasks)))
    lanes = _lanes(tasks, n)
    executor = process_pool(n, queue)
    futures: dict = {}
    pending: set = set()

    def submit(lane: int) -> None:
        nonlocal broken
        task = None if broken is not None else _next_task(lanes, lane)
        if task is None:
            return
        try:
            f = executor.submit(_pool_call, runner, task)
        except BrokenProcessPool as exc:  # the task stays unstarted: the next round runs it
            broken = exc
            return
        futures[f] = (task, lane)
        pending.add(f)

    try:
        for lane in range(len(lanes)):
            submit(lane)
        while pending:
            done, _ = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            pending.difference_update(done)
            drain()
            for f in done:
                task, lane = futures[f]
                try:
                    row = f.result()
                except BrokenProcessPool as exc:
                    broken = exc
                except Exception as exc:  # noqa: BLE001 - outside the case (e.g. the runner itself)
                    failed[task.case_id] = f"{type(exc).__name__}: {exc}"
                else:
                    finished.add(task.case_id)
                    record(row)
                submit(lane)
    except BaseException:
        stop_pool(executor)
        raise
    executor.shutdown(wait=True)
    drain()
    unfinished = [t for t in tasks if t.case_id not in finished and t.case_id not in failed]
    if broken is not None:
        submitted = {t.case_id for t, _ in futures.values()}
        suspects = ([t for t in unfinished if t.case_id in started]
                    or [t for t in unfinished if t.case_id in submitted])
        for t in suspects:
            failed[t.case_id] = f"worker process died ({type(broken).__name__}: {broken})"
        ids = {t.case_id for t in suspects}
        unfinished = [t for t in unfinished if t.case_id not in ids]
    return unfinished, failed


def run_processes(tasks: list[Task], record, runner, workers: int) -> None:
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


def run_dask(tasks: list[Task], record, runner, scheduler, workers: int | None) -> None:
    dask = DaskClient(scheduler, min(workers or cores(), len(tasks)))
    from dask.distributed import as_completed

    client = dask.client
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
        dask.close()


__all__ = ["cores", "run_dask", "run_inline", "run_processes"]
