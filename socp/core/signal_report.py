"""How a route's traffic signals were met: the typed report a :class:`.result.Result`
carries (``result.signal_report``). The choice of windows itself is an application, a
search over full solves (``socp/apps/signals/``); this module holds only its record, so
that ``result.py`` needs nothing of the search."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np


@dataclass(frozen=True)
class SignalRow:
    """One signal as the bus met it under the chosen plan."""

    signal: int  # 1-based
    position_m: float
    window: int  # index of the green window passed in (halted: left at the start of)
    green_from_s: float
    green_to_s: float
    passing_time_s: float  # when the bus passes (a halt: when it leaves)
    speed_kmh: float
    stopped: bool  # halted at the line until green
    wait_s: float  # how long it stood there (0 when passing)
    outside_green_s: float  # how far the passing time lies outside green (0 on green)


@dataclass(frozen=True)
class SignalTrial:
    """One full solve made choosing the windows: the plan, why it was tried, what came of it."""

    plan: str  # e.g. "1:halt 0, 2:3" (SignalPlan.describe)
    why: str
    outcome: str  # "objective 48.792828 MJ", "not kept: not verified", "infeasible: ..."
    objective_mj: float | None = None  # the verified optimum's objective, when there is one


@dataclass
class SignalReport:
    """How the signals were met: per signal its window, passing time and whether the bus
    stopped; the objective without the signals (their price) and the trials made."""

    signals: list[SignalRow]
    objective_without_mj: float
    objective_mj: float
    figures_without: dict = field(repr=False)
    trials: list[SignalTrial] = field(default_factory=list)
    time_s: float = 0.0  # wall time of the whole choice, every solve included
    choice_time_s: float = 0.0  # of which choosing plans between the solves (reachability, shortest paths)
    # the optimum without the signals, for the figure: node positions, speeds, timetable times
    without_m: np.ndarray = field(default=None, repr=False)
    without_mps: np.ndarray = field(default=None, repr=False)
    without_time_s: np.ndarray = field(default=None, repr=False)

    def summary(self) -> dict:
        return {"signals": [asdict(r) for r in self.signals], "objective_without_signals_mj": self.objective_without_mj,
                "objective_mj": self.objective_mj, "price_mj": self.objective_mj - self.objective_without_mj,
                "without_signals": self.figures_without, "trials": [asdict(t) for t in self.trials],
                "time_s": self.time_s, "choice_time_s": self.choice_time_s}


__all__ = ["SignalReport", "SignalRow", "SignalTrial"]
