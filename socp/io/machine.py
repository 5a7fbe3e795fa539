"""What this machine offers the process: its cores (the worker pools' count, and whether a
figure process has one to itself: ``figure_process.a_core_is_free``)."""

from __future__ import annotations

import os


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


__all__ = ["cores"]
