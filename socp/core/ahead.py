"""Sensitivities computed on a thread while the SCP's optimum is re-driven.

A sizing step needs the sensitivities of every evaluation, and they depend only on the SCP's
last convex solve (``DualPoint``), not on the exact re-drive that follows it. Clarabel
releases the GIL while it solves, so the re-drive's interior point and the sensitivities'
re-assemblies and adjoint run on two cores where one is free (a sizing's one-route
evaluation, or the end of a round whose other size finished first). Nothing changes in
what either computes; where the re-drive refuses the optimum and the SCP goes on, the
sensitivities of the refused point are dropped.
"""

from __future__ import annotations

import threading

from ..model import Grid, Vehicle
from .sensitivity import DualPoint, Sensitivities, sensitivities


class SensitivitiesAhead:
    """``sensitivities(grid, vehicle, point, keys)`` on a thread of its own, started now."""

    def __init__(self, grid: Grid, vehicle: Vehicle, point: DualPoint, keys):
        self.keys = frozenset(keys)
        self._out: Sensitivities | None = None
        self._thread = threading.Thread(target=self._run, args=(grid, vehicle, point), daemon=True,
                                        name="socp-sensitivities")
        self._thread.start()

    def _run(self, grid: Grid, vehicle: Vehicle, point: DualPoint) -> None:
        try:
            self._out = sensitivities(grid, vehicle, point, keys=tuple(self.keys))
        except Exception:  # noqa: BLE001 - Result.sensitivities_of computes them again and raises there
            self._out = None

    def result(self) -> Sensitivities | None:
        """The sensitivities (None if their computation raised), once the thread is done."""
        self._thread.join()
        return self._out


__all__ = ["SensitivitiesAhead"]
