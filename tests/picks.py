"""Random test cases written once, drawn two ways: by hypothesis (the slow campaigns: it
explores and shrinks) or from a seeded NumPy generator (the default run: the same cases
whatever hypothesis release is installed, since hypothesis's derandomized draws change
between releases, and a share measured on a handful of cases would move with them).

A case is a function of a ``pick`` with ``integers``, ``floats``, ``booleans``,
``sampled_from`` and ``floats_list``; :func:`seeded_cases` and :func:`strategy` draw it."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st


class HypothesisPick:
    def __init__(self, draw):
        self._draw = draw

    def integers(self, lo: int, hi: int) -> int:
        return self._draw(st.integers(lo, hi))

    def floats(self, lo: float, hi: float) -> float:
        return self._draw(st.floats(lo, hi))

    def booleans(self) -> bool:
        return self._draw(st.booleans())

    def sampled_from(self, options):
        return self._draw(st.sampled_from(list(options)))

    def floats_list(self, lo: float, hi: float, n: int) -> list[float]:
        return self._draw(st.lists(st.floats(lo, hi), min_size=n, max_size=n))


class SeededPick:
    """The same calls from ``numpy.random.Generator`` (bounds inclusive as hypothesis's)."""

    def __init__(self, seed: int):
        self._rng = np.random.default_rng(seed)

    def integers(self, lo: int, hi: int) -> int:
        return int(self._rng.integers(lo, hi + 1))

    def floats(self, lo: float, hi: float) -> float:
        return float(self._rng.uniform(lo, hi))

    def booleans(self) -> bool:
        return bool(self._rng.random() < 0.5)

    def sampled_from(self, options):
        options = list(options)
        return options[int(self._rng.integers(len(options)))]

    def floats_list(self, lo: float, hi: float, n: int) -> list[float]:
        return [self.floats(lo, hi) for _ in range(n)]


def strategy(case):
    """A hypothesis strategy that draws ``case(pick)``."""
    return st.composite(lambda draw: case(HypothesisPick(draw)))()


def seeded_cases(case, n: int, seed: int) -> list:
    """``n`` cases, case ``i`` from the seed ``seed + i`` (one more case does not move the others)."""
    return [case(SeededPick(seed + i)) for i in range(n)]
