"""Traffic signals on a route: where they stand and when they are green (docs/method.md,
section 9).

Signal i at ``position_m[i]`` is green from ``first_green_s[i] + n (green_s[i] + red_s[i])``
for ``green_s[i]`` seconds, n = 0, 1, 2, ... (red before its first green), on the route's
clock: time 0 is the arrival at the first stop, and the bus keeps its timetable (it leaves
stop j at the sum of the budgets and dwells before it). A bus passes a signal when its
front crosses the position; it passes on green when that moment lies in a green window.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError

FIELDS = ("signal_position_m", "t_first_green_s", "green_s", "red_s")
# The solver aims this far inside each green window (s): the 1 Hz cycle written out, which a
# simulator interpolates linearly between samples, then passes on green too (a bus leaving a
# halt at the green start would otherwise seem to roll a fraction of a second early).
GREEN_MARGIN_S = 1.0


@dataclass(frozen=True, eq=False)
class Signals:
    position_m: np.ndarray
    first_green_s: np.ndarray
    green_s: np.ndarray
    red_s: np.ndarray
    source: str = "signals"
    rows: tuple = ()  # how errors name each signal (e.g. "line 4"); default "signal i"

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 - frozen dataclass
        arrays = []
        for name in ("position_m", "first_green_s", "green_s", "red_s"):
            try:
                arr = np.atleast_1d(np.asarray(getattr(self, name), dtype=float))
            except (TypeError, ValueError):
                raise InputError(f"{self.source}: signal {name} must be numbers") from None
            arrays.append(arr)
            set_(name, arr)
        if len({a.size for a in arrays}) != 1:
            raise InputError(f"{self.source}: every signal needs a position, a first green, a green and a red time")
        if not self.rows:
            set_("rows", tuple(f"signal {i + 1}" for i in range(self.n)))
        for i in range(self.n):
            w = f"{self.source}: {self.rows[i]}"
            for field, a in zip(FIELDS, arrays):
                if not np.isfinite(a[i]):
                    raise InputError(f"{w}: {field} is {a[i]:g}; every field must be a finite number")
            if self.green_s[i] <= 0:
                raise InputError(f"{w}: green_s must be > 0 s, got {self.green_s[i]:g}")
            if self.red_s[i] < 0:
                raise InputError(f"{w}: red_s must be >= 0 s, got {self.red_s[i]:g}")
            if self.first_green_s[i] < 0:
                raise InputError(f"{w}: t_first_green_s must be >= 0 s (time from the trip's start), "
                                 f"got {self.first_green_s[i]:g}")
            if i and self.position_m[i] <= self.position_m[i - 1]:
                raise InputError(f"{w}: signal positions must increase ({self.position_m[i]:g} m after "
                                 f"{self.position_m[i - 1]:g} m)")

    @property
    def n(self) -> int:
        return self.position_m.size

    @property
    def cycle_s(self) -> np.ndarray:
        return self.green_s + self.red_s

    def window(self, i: int, n: int) -> tuple[float, float]:
        """Green window ``n`` (0 = the first) of signal ``i``: (start, end) in s."""
        a = float(self.first_green_s[i] + n * self.cycle_s[i])
        return a, a + float(self.green_s[i])

    def aimed_window(self, i: int, n: int) -> tuple[float, float]:
        """The part of window ``n`` the solver aims at: ``GREEN_MARGIN_S`` inside each edge
        (a third of the window where it is shorter than three margins)."""
        a, b = self.window(i, n)
        margin = min(GREEN_MARGIN_S, (b - a) / 3)
        return a + margin, b - margin

    def windows_meeting(self, i: int, lo: float, hi: float) -> list[int]:
        """Indices of the green windows of signal ``i`` that meet the time span [lo, hi]."""
        if hi < lo:
            return []
        c, f, g = self.cycle_s[i], self.first_green_s[i], self.green_s[i]
        first = max(0, int(np.ceil((lo - f - g) / c - 1e-12)))
        last = int(np.floor((hi - f) / c + 1e-12))
        return [n for n in range(first, last + 1) if self.window(i, n)[1] >= lo and self.window(i, n)[0] <= hi]

    def window_at(self, i: int, t: float) -> int:
        """The green window of signal ``i`` nearest to time ``t`` (the one holding it, if any)."""
        c, f = self.cycle_s[i], self.first_green_s[i]
        n0 = max(0, int(np.floor((t - f) / c)))
        return min((n for n in (n0 - 1, n0, n0 + 1) if n >= 0), key=lambda n: self.outside_s(i, t, n))

    def outside_s(self, i: int, t: float, n: int | None = None) -> float:
        """How far time ``t`` lies outside green window ``n`` of signal ``i`` (the nearest
        one when ``n`` is None): 0 on green."""
        if n is None:
            n = self.window_at(i, t)
        a, b = self.window(i, n)
        return max(0.0, a - t, t - b)

    def describe(self, i: int) -> str:
        return f"signal {i + 1} at {self.position_m[i]:g} m"


def signals_from_tables(tables, where: str) -> Signals:
    """``[[signals]]`` tables of a route file: ``position_m`` (or ``signal_position_m``),
    ``t_first_green_s``, ``green_s``, ``red_s``."""
    from .toml_keys import check_keys

    if not isinstance(tables, list) or not tables:
        raise InputError(f"{where}: signals must be [[signals]] tables")
    cols = {k: [] for k in ("position", "first", "green", "red")}
    rows = []
    for i, tab in enumerate(tables):
        w = f"{where}: signals[{i}]"
        if not isinstance(tab, dict):
            raise InputError(f"{w}: must be a table")
        check_keys(tab, {"position_m", "signal_position_m", "t_first_green_s", "green_s", "red_s", "name"}, w)
        if "position_m" in tab and "signal_position_m" in tab:
            raise InputError(f"{w}: give position_m or signal_position_m, not both")
        tab = dict(tab)
        if "signal_position_m" in tab:
            tab["position_m"] = tab.pop("signal_position_m")
        for key, col in (("position_m", "position"), ("t_first_green_s", "first"), ("green_s", "green"), ("red_s", "red")):
            if key not in tab:
                raise InputError(f"{w}: {key} is missing")
            value = tab[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"{w}: {key} must be a number, got {value!r}")
            cols[col].append(float(value))
        rows.append(f"signals[{i}]")
    return Signals(np.array(cols["position"]), np.array(cols["first"]), np.array(cols["green"]), np.array(cols["red"]),
                   source=where, rows=tuple(rows))
