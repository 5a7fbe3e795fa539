"""Import in a thread what a command needs only at its end (matplotlib for its figures,
pyarrow for results.parquet) while its main thread only waits: ``socp sweep`` for its
worker processes. The modules are then ready when the figures are drawn.

Not ``socp run``, though Clarabel releases the GIL while it solves: matplotlib imported
beside the solve cost 0.2 s more CPU (3.32 s against 3.11 s, medians of three runs of the
12-interval line, bench/bench_sweep_peer.py) for no wall time shown on a loaded machine;
the import contends for the GIL with the SCP's own Python between the solves."""

from __future__ import annotations

import importlib
import threading

FIGURES = ("matplotlib.figure", "matplotlib.backends.backend_agg")
PARQUET = ("pyarrow.parquet",)


def import_in_background(*groups: tuple[str, ...]) -> None:
    """Import each group's modules in order, in a daemon thread; a group that fails to
    import is left (not installed or broken: found out where it is used)."""

    def load():
        for names in groups:
            try:
                for name in names:
                    importlib.import_module(name)
            except Exception:  # noqa: BLE001 - found out where it is used
                pass

    threading.Thread(target=load, daemon=True, name="socp-import-writers").start()


__all__ = ["FIGURES", "PARQUET", "import_in_background"]
