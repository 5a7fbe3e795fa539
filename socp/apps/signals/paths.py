"""The windows chosen as a whole: a shortest path over (signal, green window, pass or halt).

Each interval of the route is a chain of its signals. A node is one way of meeting a signal:
passing it inside an aimed green window ``[a, b]`` (``Signals.aimed_window``), or halting
at its line and leaving at the start ``a`` of one. Forward from the interval's departure,
the earliest time each node can be met follows from the earliest of its predecessors and
the pieces' minimum times (``reach.py``); backward from the interval's deadline, the latest.
A node lies on a feasible path exactly when its earliest time is no later than its latest
(a bus can always lose time, never gain it). Among the feasible paths, the one chosen is the
cheapest: a pass costs its distance in seconds from the target time (the signal-free
optimum's passing time), a halt ``HALT_COST_S`` plus how much earlier than the target it
leaves (leaving later costs nothing: the bus stands, it does not crawl). Each pass node is
tried at three times (its target clipped into its feasible span, and the span's ends).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...model import SignalPlan
from .reach import Reach

# What a halt costs in the path, in seconds of passing-time error: a hybrid crawling to a
# late green pays idle fuel all the way, so passing with more than this delay loses to a
# halt (the search then tries each halt as a pass too: a battery bus may crawl).
HALT_COST_S = 10.0
# a halt leaving later than the target costs this much per second (ties go to the nearer green)
LATE_HALT_PER_S = 0.01


@dataclass(frozen=True)
class Option:
    window: int
    halt: bool
    a: float  # aimed window (a halt leaves at a)
    b: float


@dataclass
class Choice:
    """A plan and the passing (halted: leaving) times it aims at."""

    plan: SignalPlan
    aim_s: np.ndarray
    cost_s: float


@dataclass
class Unreachable:
    """Why no path exists: the first signal with no feasible node, and its span."""

    signal: int
    interval: int
    earliest_s: float  # the earliest any way of getting there passes it (inf: cannot)
    latest_s: float  # the latest it may pass and still make the interval's deadline
    forced: bool  # a forced choice (not the road) removed the last feasible node


def options(reach: Reach, i: int, force=None) -> list[Option]:
    """The ways of meeting signal ``i`` inside its interval's time, as ``force`` allows
    (None, ``"pass"``, ``"halt"``, a window index, or a (window, halt) pair)."""
    sig = reach.route.signals
    j = reach.interval[i]
    out = []
    for w in sig.windows_meeting(i, reach.depart_s[j], reach.deadline_s[j]):
        a, b = sig.aimed_window(i, w)
        for halt in (False, True):
            if halt and not reach.depart_s[j] < a < reach.deadline_s[j]:
                continue
            if force is None or force == ("halt" if halt else "pass") or force == w or force == (w, halt):
                out.append(Option(w, halt, a, b))
    return out


def choose(reach: Reach, target_s: np.ndarray, force: dict | None = None) -> Choice | Unreachable:
    """The cheapest feasible plan (module docstring); ``force`` maps a signal to what
    :func:`options` allows it. Returns :class:`Unreachable` when no plan is feasible."""
    force = force or {}
    n = reach.route.signals.n
    windows, halts, aim = [0] * n, [False] * n, np.zeros(n)
    total = 0.0
    for chain in _chains(reach):
        found = _chain(reach, chain, target_s, force)
        if isinstance(found, Unreachable):
            return found
        cost, picks = found
        total += cost
        for i, (opt, t) in zip(chain, picks):
            windows[i], halts[i], aim[i] = opt.window, opt.halt, t
    return Choice(plan=SignalPlan(window=tuple(windows), halt=tuple(halts)), aim_s=aim, cost_s=total)


def _chains(reach: Reach) -> list[list[int]]:
    chains = []
    for i in range(reach.route.signals.n):
        if reach.first[i]:
            chains.append([])
        chains[-1].append(i)
    return chains


def _chain(reach: Reach, chain: list[int], target_s: np.ndarray, force: dict):
    j = reach.interval[chain[0]]
    opts = [options(reach, i, force.get(i)) for i in chain]
    # forward: earliest time each option can be met (its time: a pass's passing, a halt's leaving)
    early = []
    for q, i in enumerate(chain):
        e = np.full(len(opts[q]), np.inf)
        for k, o in enumerate(opts[q]):
            h = int(o.halt)
            if q == 0:
                arrive = reach.depart_s[j] + reach.before_s[i, 1, h]
            else:
                prev = [(p, early[-1][kp]) for kp, p in enumerate(opts[q - 1]) if np.isfinite(early[-1][kp])]
                arrive = min((t + reach.before_s[i, int(p.halt), h] for p, t in prev), default=np.inf)
            if o.halt:
                e[k] = o.a if arrive <= o.a else np.inf
            else:
                e[k] = max(arrive, o.a) if max(arrive, o.a) <= o.b else np.inf
        if not np.any(np.isfinite(e)):
            return _unreachable(reach, chain, q, opts, early, force)
        early.append(e)
    # backward: the latest each option can be met and the rest of the interval still made
    late = [None] * len(chain)
    for q in range(len(chain) - 1, -1, -1):
        i = chain[q]
        lat = np.full(len(opts[q]), -np.inf)
        for k, o in enumerate(opts[q]):
            h = int(o.halt)
            if q == len(chain) - 1:
                limit = reach.deadline_s[j] - reach.after_s[i, h]
            else:
                nxt = chain[q + 1]
                limit = max((_latest_into(s, late[q + 1][ks]) - reach.before_s[nxt, h, int(s.halt)]
                             for ks, s in enumerate(opts[q + 1]) if np.isfinite(late[q + 1][ks])), default=-np.inf)
            if not np.isfinite(early[q][k]):
                continue
            if o.halt:
                lat[k] = o.a if o.a <= limit else -np.inf
            else:
                lat[k] = min(o.b, limit) if early[q][k] <= min(o.b, limit) else -np.inf
        if not np.any(np.isfinite(lat)):
            return _unreachable(reach, chain, q, opts, early, force, late=True)
        late[q] = lat
    return _cheapest(reach, chain, opts, early, late, target_s)


def _latest_into(s: Option, latest: float) -> float:
    """The latest a bus may arrive at a signal met by option ``s`` (latest: its own)."""
    return s.a if s.halt else latest


def _cheapest(reach: Reach, chain, opts, early, late, target_s):
    """Shortest path through the feasible (option, time) states of one chain."""
    states = []  # per signal: [(option, time, cost of the best path to it, back-pointer)]
    for q, i in enumerate(chain):
        here = []
        for k, o in enumerate(opts[q]):
            if not (np.isfinite(early[q][k]) and np.isfinite(late[q][k])):
                continue
            times = [o.a] if o.halt else sorted({float(np.clip(target_s[i], early[q][k], late[q][k])),
                                                 float(early[q][k]), float(late[q][k])})
            for t in times:
                own = _cost(o, t, target_s[i])
                if q == 0:
                    here.append((o, t, own, None))
                    continue
                best, back = np.inf, None
                for b, (p, tp, cp, _) in enumerate(states[-1]):
                    if tp + reach.before_s[i, int(p.halt), int(o.halt)] <= t + 1e-9 and cp < best:
                        best, back = cp, b
                if back is not None:
                    here.append((o, t, best + own, back))
        states.append(here)
    end = min(range(len(states[-1])), key=lambda b: states[-1][b][2], default=None)
    if end is None:  # cannot happen when every node is feasible; kept as a plain refusal
        return _unreachable(reach, chain, len(chain) - 1, opts, early, {}, late=True)
    cost, picks = states[-1][end][2], []
    for q in range(len(chain) - 1, -1, -1):
        o, t, _, back = states[q][end]
        picks.append((o, t))
        end = back
    return cost, picks[::-1]


def _cost(o: Option, t: float, target: float) -> float:
    if o.halt:
        return HALT_COST_S + max(0.0, target - t) + LATE_HALT_PER_S * max(0.0, t - target)
    return abs(t - target)


def _unreachable(reach: Reach, chain, q, opts, early, force, late: bool = False) -> Unreachable:
    i, j = chain[q], reach.interval[chain[q]]
    if q == 0:
        earliest = reach.depart_s[j] + reach.before_s[i, 1, 0]
    else:
        earliest = min((t + reach.before_s[i, int(p.halt), 0] for p, t in zip(opts[q - 1], early[q - 1])
                        if np.isfinite(t)), default=np.inf)
    latest = reach.deadline_s[j] - sum(reach.before_s[k, 0, 0] for k in chain[q + 1:]) - reach.after_s[chain[-1], 0]
    return Unreachable(signal=i, interval=int(j), earliest_s=float(earliest), latest_s=float(latest),
                       forced=any(k in force for k in chain))


__all__ = ["HALT_COST_S", "Choice", "Option", "Unreachable", "choose", "options"]
