"""What the sweep sends to its workers to run a case: :func:`worker.run_case` under a name
whose module imports nothing, so that pickling it (pickle imports a function's module to
name it) does not load the solver into the sweep's own process, which never solves."""

from __future__ import annotations


def run_task(task) -> dict:
    """:func:`worker.run_case` of ``task`` (a :class:`cases.Task`)."""
    from .worker import run_case

    return run_case(task)


__all__ = ["run_task"]
