"""The order a sweep runs its cases in: neighbour to neighbour.

A crossed grid is walked as a snake (a reflected mixed-radix Gray code): each case differs
from the one before it in one parameter by one step of its list, the inner parameters
running back and forth instead of jumping back to their first value. A worker warm-starts a
case from the optimum of its nearest finished case and moves its assembled solver from the
last one (``worker.py``): along the snake the last case is always one step away. An explicit
list of cases keeps its order. The table a sweep returns keeps grid order."""

from __future__ import annotations

from collections.abc import Mapping


def snake(shape: tuple[int, ...]) -> list[tuple[int, ...]]:
    """Every index of a grid of ``shape`` (first axis outermost), consecutive ones one step apart."""
    if not shape:
        return [()]
    inner = snake(shape[1:])
    return [(i, *rest) for i in range(shape[0]) for rest in (inner if i % 2 == 0 else inner[::-1])]


def walk(params, n_cases: int) -> list[int]:
    """The positions of ``expand_cases(params)`` (``n_cases`` of them) in the order to run them."""
    if not isinstance(params, Mapping):
        return list(range(n_cases))
    shape = tuple(1 if isinstance(v, (str, bytes)) or not hasattr(v, "__len__") else len(v) for v in params.values())
    flat = []
    for index in snake(shape):
        k = 0
        for i, n in zip(index, shape):
            k = k * n + i
        flat.append(k)
    return flat if sorted(flat) == list(range(n_cases)) else list(range(n_cases))


def neighbour_order(tasks: list, params, n_cases: int) -> list:
    """``tasks`` (route-major, ``n_cases`` per route, grid order) route by route along :func:`walk`."""
    order = walk(params, n_cases)
    return [tasks[start + k] for start in range(0, len(tasks), n_cases) for k in order]


__all__ = ["neighbour_order", "snake", "walk"]
