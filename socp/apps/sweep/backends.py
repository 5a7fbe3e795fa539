"""Where the cases run: in this process, on a local process pool, or on a Dask cluster.

Each backend takes the tasks (grid order), a ``record(row)`` callback (called in this
process, once per task) and the ``runner`` (:func:`run_case`, or a stand-in in tests). The
order they run in, and the finished optima each starts from, are the :class:`Planner`'s
(``order.py``): a worker's row brings its optimum back (``OPTIMUM``, taken off before the row
is recorded). A task that raises outside its case or whose worker dies is tried once more,
then recorded as a :func:`failed_row`.
"""

from __future__ import annotations

from ..pool import DaskClient, cores, mp_context, process_pool, say_started, stop_pool
from .cases import OPTIMUM, Task, failed_row
from .order import Planner


def _finished(planner: Planner, task: Task, row: dict, slot: int) -> dict:
    """``row`` without its optimum, which the planner keeps for the cases near it."""
    planner.done(task, row.pop(OPTIMUM, None), slot)
    return row


def run_inline(tasks: list[Task], record, runner) -> None:
    planner = Planner(tasks)
    while (task := planner.next()) is not None:
        first = None
        for _ in (1, 2):
            try:
                row = runner(task)
                break
            except Exception as exc:  # noqa: BLE001 - outside the case: retry once, then a row
                if first is not None:
                    row = failed_row(task, f"failed twice: {first}; retry: {type(exc).__name__}: {exc}")
                first = f"{type(exc).__name__}: {exc}"
        record(_finished(planner, task, row, 0))


def _pool_call(runner, task: Task):
    say_started(task.case_id)
    return runner(task)


def _pool_round(tasks: list[Task], record, runner, workers: int, ctx) -> tuple[list[Task], dict[str, str]]:
    """Run ``tasks`` on a fresh pool. Returns (tasks never started, {case_id: error}) of the
    tasks that did not finish: started ones (suspects) and those that raised.

    One case per worker is in flight (a slot each); a slot's next case is submitted when its
    last one returns, so that the worker that just finished (the only one idle) takes it:
    the pending case with the best start among every case finished so far (:class:`Planner`),
    those optima sent with it."""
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
    planner = Planner(tasks)
    executor = process_pool(n, queue)
    futures: dict = {}
    pending: set = set()

    def submit(slot: int) -> None:
        nonlocal broken
        task = None if broken is not None else planner.next(slot)
        if task is None:
            return
        try:
            f = executor.submit(_pool_call, runner, task)
        except BrokenProcessPool as exc:  # the task stays unstarted: the next round runs it
            broken = exc
            return
        futures[f] = (task, slot)
        pending.add(f)

    try:
        for slot in range(n):
            submit(slot)
        while pending:
            done, _ = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            pending.difference_update(done)
            drain()
            for f in done:
                task, slot = futures[f]
                try:
                    row = f.result()
                except BrokenProcessPool as exc:
                    broken = exc
                    planner.done(task, None, slot)
                except Exception as exc:  # noqa: BLE001 - outside the case (e.g. the runner itself)
                    failed[task.case_id] = f"{type(exc).__name__}: {exc}"
                    planner.done(task, None, slot)
                else:
                    finished.add(task.case_id)
                    record(_finished(planner, task, row, slot))
                submit(slot)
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
        for t in Planner(tasks).sequence():  # all at once: each worker keeps its own optima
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
                row.pop(OPTIMUM, None)
                record(row)
            f.release()
    finally:
        dask.close()


__all__ = ["cores", "run_dask", "run_inline", "run_processes"]
