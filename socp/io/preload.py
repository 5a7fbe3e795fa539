"""Import on a thread what a command needs only at its end (matplotlib for its figures,
pyarrow for results.parquet) while its main thread solves or waits for workers: the modules
are ready when the figures are drawn.

``socp sweep`` (its workers solve) and ``socp size`` on one core (its routes solve; the import
overlaps Clarabel and numpy, which release the GIL; with a second core its figure is drawn in
a process of its own, ``figure_process``: a thread overlapped little of the import with a
sizing's solves in this process, whose own Python holds the GIL). Not ``socp run``:
matplotlib imported beside its solve cost 0.2 s more CPU (3.32 s against 3.11 s, medians of
three runs of the 12-interval line, bench/bench_sweep_peer.py) for no wall time shown on a
loaded machine; the import contends for the GIL with the SCP's own Python between the
solves. Code that draws calls :func:`wait` first (one thread imports a module at a time)."""

from __future__ import annotations

import importlib
import threading

FIGURES = ("matplotlib.figure", "matplotlib.backends.backend_agg")  # a Figure, saved as PNG
PARQUET = ("pyarrow.parquet",)
_threads: list[threading.Thread] = []


def start(*groups: tuple[str, ...]) -> None:
    """Import each group's modules in order, on a daemon thread; a group that fails to import
    is left (not installed or broken: found out where it is used)."""

    def load():
        for names in groups:
            try:
                for name in names:
                    importlib.import_module(name)
            except Exception:  # noqa: BLE001 - found out where it is used
                pass

    thread = threading.Thread(target=load, daemon=True, name="socp-preload")
    _threads.append(thread)
    thread.start()


def wait() -> None:
    """Until every preload started has finished."""
    for thread in list(_threads):
        thread.join()


__all__ = ["FIGURES", "PARQUET", "start", "wait"]
