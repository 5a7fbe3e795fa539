"""The verified optima one solver has found on its grid, one per vehicle, so that the next
vehicle of a sizing loop starts near its optimum: at its own if solved before (one solve),
else extrapolated along the line of sizes through the two nearest (a secant) where that
line's last step showed the secant to land closer than the nearest optimum alone, else at
the nearest's optimum."""

from __future__ import annotations

import dataclasses
from functools import lru_cache
from numbers import Real

import numpy as np

from ..model import Vehicle

# optima kept per solver, and at most this many speeds in all (8 MB: a sweep's worker keeps
# a solver per route; on 50 000 nodes 20 optima)
KEPT = 32
KEPT_VALUES = 1_000_000
# a secant extrapolates at most this many of its two vehicles' step (the sweep's worker too)
EXTRAPOLATE_MAX = 2.0
# three vehicles are on one line of sizes where the step to the new one leaves the line
# through the other two by at most this fraction of its length (log sizes: battery_scale
# moves energies, powers and 1/R by one factor; the mass it adds bends the line by 1e-4)
COLLINEAR = 0.02


@lru_cache(maxsize=512)
def _key(vehicle: Vehicle) -> tuple[tuple, np.ndarray]:
    """(the values that are not numbers, the numbers as floats): what distances compare.
    Cached: a loop asks for the same few vehicles some 25 times a case."""
    other, numbers = [], []
    for f in dataclasses.fields(vehicle):
        x = getattr(vehicle, f.name)
        if isinstance(x, Real) and not isinstance(x, bool):
            numbers.append(float(x))
        else:
            other.append((f.name, x))
    numbers = np.array(numbers)
    numbers.setflags(write=False)  # shared by every caller of the cache
    return tuple(other), numbers


def _comparable(a: Vehicle, b: Vehicle) -> bool:
    return type(a) is type(b) and _key(a)[0] == _key(b)[0]


def vehicle_distance(a: Vehicle, b: Vehicle) -> float:
    """Sum over the numeric fields of their relative differences (0 for the same vehicle; 1
    for a finite against an infinite one); infinite where any other field differs (another
    powertrain: no start in common)."""
    if not _comparable(a, b):
        return float("inf")
    x, y = _key(a)[1], _key(b)[1]
    moved = x != y  # an equal field adds 0, also where both are infinite (no deceleration limit)
    x, y = x[moved], y[moved]
    scale = np.maximum(np.abs(x), np.abs(y))
    finite = np.isfinite(scale)
    return float(np.sum(np.abs(x[finite] - y[finite]) / scale[finite]) + np.count_nonzero(~finite))


def secant_step(c: Vehicle, a: Vehicle, b: Vehicle) -> float | None:
    """``t`` such that ``c`` is ``a + t (a - b)`` in log sizes, where the three are on one
    line of sizes (``COLLINEAR``) and ``|t| <= EXTRAPOLATE_MAX``; else None (e.g. two sizes
    changed in different proportions, or a field that changes sign or leaves 0)."""
    if not (_comparable(c, a) and _comparable(a, b)):
        return None
    xs = [_key(v)[1] for v in (c, a, b)]
    moved = (xs[0] != xs[1]) | (xs[1] != xs[2])
    if not moved.any():
        return None
    x = np.stack([v[moved] for v in xs])
    if np.any(x == 0) or not np.all(np.isfinite(x)) or np.any(np.sign(x) != np.sign(x[0])):
        return None
    u = np.log(np.abs(x))
    step, back = u[0] - u[1], u[1] - u[2]
    size = float(back @ back)
    if not size > 0:
        return None
    t = float(step @ back) / size
    if abs(t) > EXTRAPOLATE_MAX or np.linalg.norm(step - t * back) > COLLINEAR * np.linalg.norm(step):
        return None
    return t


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

    def _by_distance(self, vehicle: Vehicle) -> list[tuple[float, Vehicle, np.ndarray]]:
        """The comparable optima, nearest first (of two as near, the later one)."""
        found = [(vehicle_distance(w, vehicle), -i, w, v) for i, (w, v) in enumerate(self._items)]
        return [(d, w, v) for d, _, w, v in sorted((f for f in found if f[0] < np.inf), key=lambda f: f[:2])]

    def nearest(self, vehicle: Vehicle) -> np.ndarray | None:
        """The optimum of the nearest vehicle (the later one of two as near), or None if none
        is comparable."""
        near = self._by_distance(vehicle)
        return near[0][2].copy() if near else None

    def start(self, vehicle: Vehicle, v_min: np.ndarray, v_max: np.ndarray) -> tuple[np.ndarray | None, str]:
        """Where a run for ``vehicle`` starts, and how it was found: ("own" its own optimum,
        "extrapolated", "nearest"; None and "" with nothing comparable). Extrapolated: the
        secant through the nearest optimum ``a`` and the nearest ``b`` on the line of sizes
        through ``a`` and ``vehicle`` (``secant_step``), clipped to ``[v_min, v_max]``; only
        where the same secant one step back (``b`` and the next on the line predicting ``a``)
        landed nearer ``a``'s optimum than ``b``'s own did: the optimum's path bends where
        a limit starts or stops binding (12 battery scales 0.6-5 on the 12-interval line:
        from 1.0 and 0.6 the secant lands at 1.4 1.6 times farther than 1.0's optimum;
        from 2.2 on 2-6 times nearer)."""
        near = self._by_distance(vehicle)
        if not near:
            return None, ""
        d_a, a, v_a = near[0]
        if d_a == 0:
            return v_a.copy(), "own"
        line = next(((w, v, t) for _, w, v in near[1:] if (t := secant_step(vehicle, a, w)) is not None), None)
        if line is not None:
            b, v_b, t = line
            # the step before: from b and the next one on the line, to a
            back = next(((v, s) for _, w, v in self._by_distance(b)
                         if w is not a and (s := secant_step(a, b, w)) is not None), None)
            if back is not None:
                v_c, s = back
                predicted = np.clip(v_b + s * (v_b - v_c), v_min, v_max)
                if np.sum(np.abs(predicted - v_a)) < np.sum(np.abs(v_b - v_a)):
                    return np.clip(v_a + t * (v_a - v_b), v_min, v_max), "extrapolated"
        return v_a.copy(), "nearest"
