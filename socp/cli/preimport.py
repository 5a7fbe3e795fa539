"""Import in a thread what a command needs only at its end (matplotlib for its figures,
pyarrow for results.parquet), while its main thread waits for what does not hold the GIL:
Clarabel's solves (``socp run``), the worker processes (``socp sweep``). The modules are
then ready when the figures are drawn; the CPU time is the same, the wall time shorter."""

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
