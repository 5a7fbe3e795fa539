"""matplotlib imported on a thread of its own while the command solves, for a figure drawn
at the end: its 0.4-0.6 s of import then overlap the solves, which release the GIL inside
Clarabel and numpy, instead of following them (``socp size`` on a 6-interval line:
bench/bench_size.py --process). The figure's code calls :func:`wait` before its own import
(one thread imports matplotlib at a time, never two halves of it)."""

from __future__ import annotations

import threading

_MODULES = ("matplotlib.figure", "matplotlib.backends.backend_agg")  # a Figure, saved as PNG
_thread: threading.Thread | None = None


def _load() -> None:
    import importlib

    for name in _MODULES:
        try:
            importlib.import_module(name)
        except ImportError:  # the figure's own import says so, in the main thread
            return


def start() -> None:
    """Begin importing matplotlib on a daemon thread (once)."""
    global _thread
    if _thread is None:
        _thread = threading.Thread(target=_load, name="matplotlib-preload", daemon=True)
        _thread.start()


def wait() -> None:
    """Until the preload (if started) has finished."""
    if _thread is not None:
        _thread.join()


__all__ = ["start", "wait"]
