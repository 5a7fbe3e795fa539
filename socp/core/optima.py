"""The verified optima one solver has found on its grid, one per vehicle, so that the next
vehicle of a sizing loop starts from the optimum of the nearest one (a size met before, e.g.
on the way back of a loop, starts at its own optimum and needs one solve)."""

from __future__ import annotations

import dataclasses
from numbers import Real

import numpy as np

from ..model import Vehicle

# optima kept per solver, and at most this many speeds in all (8 MB: a sweep's worker keeps
# a solver per route; on 50 000 nodes 20 optima)
KEPT = 32
KEPT_VALUES = 1_000_000


def vehicle_distance(a: Vehicle, b: Vehicle) -> float:
    """Sum over the numeric fields of their relative differences (0 for the same vehicle);
    infinite where any other field differs (another powertrain: no start in common)."""
    total = 0.0
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, Real) and isinstance(y, Real) and not isinstance(x, bool) and not isinstance(y, bool):
            scale = max(abs(x), abs(y))
            total += abs(x - y) / scale if scale > 0 else 0.0
        elif not (x is y or np.array_equal(np.asarray(x, dtype=object), np.asarray(y, dtype=object))):
            return float("inf")
    return total


class Optima:
    """Node speeds of verified optima by vehicle (the most recent ``KEPT``, fewer on grids
    of more than ``KEPT_VALUES / KEPT`` nodes)."""

    def __init__(self):
        self._items: list[tuple[Vehicle, np.ndarray]] = []

    def __len__(self) -> int:
        return len(self._items)

    def add(self, vehicle: Vehicle, v_mps: np.ndarray) -> None:
        self._items = [(w, v) for w, v in self._items if vehicle_distance(w, vehicle) > 0]
        self._items.append((vehicle, np.array(v_mps, dtype=float)))
        del self._items[:-max(1, min(KEPT, KEPT_VALUES // max(self._items[-1][1].size, 1)))]

    def has(self, vehicle: Vehicle) -> bool:
        """This very vehicle's optimum is kept."""
        return any(vehicle_distance(w, vehicle) == 0 for w, _ in self._items)

    def nearest(self, vehicle: Vehicle) -> np.ndarray | None:
        """The optimum of the nearest vehicle (the later one of two as near), or None if none
        is comparable."""
        best, out = float("inf"), None
        for w, v in reversed(self._items):
            d = vehicle_distance(w, vehicle)
            if d < best:
                best, out = d, v
        return None if out is None else out.copy()
