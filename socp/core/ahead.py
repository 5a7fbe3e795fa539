"""Sensitivities computed on a thread while the SCP's optimum is re-driven, and the table's
reference driven exactly on a thread while the SCP solves.

A sizing step needs the sensitivities of every evaluation, and they depend only on the SCP's
last convex solve (``DualPoint``), not on the exact re-drive that follows it. Clarabel
releases the GIL while it solves, so the re-drive's interior point and the sensitivities'
re-assemblies and adjoint run on two cores where one is free (a sizing's one-route
evaluation, or the end of a round whose other size finished first). Nothing changes in
what either computes; where the re-drive refuses the optimum and the SCP goes on, the
sensitivities of the refused point are dropped.

A caller that will print the whole summary (``socp run``: ``solve(..., summary_ahead=True)``)
has the reference column's exact drive, one fixed-speed Clarabel solve, done beside the SCP's
own solves, whose interior point holds one core.
"""

from __future__ import annotations

import threading

import numpy as np

from ..model import Grid, Vehicle
from .evaluate import Evaluation, evaluate_profile
from .sensitivity import DualPoint, Sensitivities, sensitivities


# The names of these threads start so: they run Clarabel's and qdldl's native code, which a
# process must not finalise under them (``socp/cli/__init__.py``, ``main``)
NATIVE_THREAD_PREFIX = "socp-native-"


class SensitivitiesAhead:
    """``sensitivities(grid, vehicle, point, keys)`` on a thread of its own, started now
    (``keys`` True: all of them; ``self.keys`` None then)."""

    def __init__(self, grid: Grid, vehicle: Vehicle, point: DualPoint, keys):
        self.keys = None if keys is True else frozenset(keys)
        self._out: Sensitivities | None = None
        self._thread = threading.Thread(target=self._run, args=(grid, vehicle, point), daemon=True,
                                        name=NATIVE_THREAD_PREFIX + "sensitivities")
        self._thread.start()

    def _run(self, grid: Grid, vehicle: Vehicle, point: DualPoint) -> None:
        try:
            self._out = sensitivities(grid, vehicle, point, keys=None if self.keys is None else tuple(self.keys))
        except Exception:  # noqa: BLE001 - Result.sensitivities_of computes them again and raises there
            self._out = None

    def result(self) -> Sensitivities | None:
        """The sensitivities (None if their computation raised), once the thread is done."""
        self._thread.join()
        return self._out


class ReferenceAhead:
    """``evaluate_profile(grid, vehicle, v)`` (the table's reference driven exactly) on a
    thread of its own, started now."""

    def __init__(self, grid: Grid, vehicle: Vehicle, v: np.ndarray):
        self._out: Evaluation | None = None
        self._failed: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(grid, vehicle, np.asarray(v, float)), daemon=True,
                                        name=NATIVE_THREAD_PREFIX + "reference")
        self._thread.start()

    def _run(self, grid: Grid, vehicle: Vehicle, v: np.ndarray) -> None:
        try:
            self._out = evaluate_profile(grid, vehicle, v)
        except BaseException as exc:  # noqa: BLE001 - raised where the result is asked for
            self._failed = exc

    def result(self) -> Evaluation:
        """The evaluation, once the thread is done; what it raised is raised here."""
        self._thread.join()
        if self._failed is not None:
            raise self._failed
        return self._out


__all__ = ["NATIVE_THREAD_PREFIX", "ReferenceAhead", "SensitivitiesAhead"]
