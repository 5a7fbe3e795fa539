"""The order a sweep runs its cases in, and which finished optima each case starts from.

A case's parameters place it on a grid: per route (and vehicle file), each numeric
parameter's distinct values sorted, a case at the positions of its values (an explicit list
of cases too). A worker starts a case from finished optima (``worker.py``); how good that
start is decides its SCP solves. Measured on a 5 x 4 battery x generator grid of the
12-interval line at 10 m (every case's optimum solved to 1e-5, then each start's eq. (25)
distance from it): one step's neighbour 0.048 m/s (median), the line through two cases
(extrapolated) 0.020, the parallelogram of three (``a + b - c``, one step along each of two
parameters) 0.0047. The SCP contracts by about 0.08 a solve, so from a parallelogram eq. (25)
(1e-3 m/s) holds after two solves, from the others after three.

:class:`Planner` hands each free worker the pending case with the best start there is among
all finished cases, whichever worker finished them (their optima go with the task):
a parallelogram first, then a line, then a neighbour one step away, then the nearest
finished case; ties go to the case nearest the worker's last one, then to grid order. A
route's first case has none: the first worker takes the grid's first corner; the next
starts another route where one has no case in flight, else the far end of the longest grid
line through a case in flight (the two then walk that line towards each other, and every
case beside a finished line starts from a parallelogram; a cost model of 5 / 3.5 / 3 / 2
solves for a cold / neighbour / line / parallelogram start gave it 56.5 solves on the 5 x 4
grid against 57 for the opposite corner). With one worker (``workers=0``, and Dask's all-at-once submission)
the same rule gives a fixed sequence (:meth:`Planner.sequence`). The table a sweep returns
keeps grid order."""

from __future__ import annotations

import dataclasses
import itertools

# how a case's start is made, best first (Planner's ranks)
PARALLELOGRAM, LINE, NEIGHBOUR, FAR, COLD = range(5)


def grid_index(tasks: list) -> dict[str, tuple]:
    """Each task's place: (group, position along each numeric parameter), where a group is
    a route with the string parameters (a vehicle file: no start across powertrains) and a
    position is the rank of the case's value among its group's distinct values."""
    groups: dict[tuple, list] = {}
    for t in tasks:
        params = dict(t.params)
        group = (t.route.label, tuple((k, v) for k, v in params.items() if isinstance(v, str)),
                 tuple(k for k, v in params.items() if not isinstance(v, str)))
        groups.setdefault(group, []).append((t, params))
    index = {}
    for group, members in groups.items():
        keys = group[2]
        values = {k: sorted({p[k] for _, p in members}) for k in keys}
        for t, p in members:
            index[t.case_id] = (group, tuple(values[k].index(p[k]) for k in keys))
    return index


def _steps(n: int):
    """Unit steps along each of ``n`` axes, both ways."""
    for axis in range(n):
        for sign in (1, -1):
            yield axis, sign


def _moved(pos: tuple, axis: int, by: int) -> tuple:
    return pos[:axis] + (pos[axis] + by,) + pos[axis + 1:]


class Planner:
    """The next case for a free worker (its ``slot``) and the finished optima it starts
    from (the task's ``starts``), from the cases finished so far (:meth:`done`)."""

    def __init__(self, tasks: list):
        self.index = grid_index(tasks)
        self.order = {t.case_id: k for k, t in enumerate(tasks)}  # grid order: the last tie-break
        self.pending = {t.case_id: t for t in tasks}
        self.at = {place: cid for cid, place in self.index.items() if cid in self.pending}
        self.size: dict[tuple, tuple] = {}  # group -> the number of values along each axis
        for group, pos in self.index.values():
            old = self.size.get(group, pos)
            self.size[group] = tuple(max(a, b + 1) for a, b in zip(old, pos))
        self.solved: dict[tuple, dict[tuple, tuple]] = {}  # group -> position -> (params items, speed)
        self.frontier: set[str] = set()  # pending cases within two steps of a finished one
        self.flying: dict[int, tuple] = {}  # slot -> (group, position) in flight
        self.last: dict[int, tuple] = {}  # slot -> (group, position) of its last case

    def __len__(self) -> int:
        return len(self.pending)

    def _start(self, group, pos) -> tuple[int, list]:
        """(rank, positions of the finished cases it uses) of the best start at ``pos``."""
        solved = self.solved.get(group, {})
        if not solved:
            return COLD, []
        n = len(pos)
        for (a, sa), (b, sb) in itertools.combinations(_steps(n), 2):
            if a != b:
                p, q = _moved(pos, a, -sa), _moved(pos, b, -sb)
                r = _moved(p, b, -sb)
                if p in solved and q in solved and r in solved:
                    return PARALLELOGRAM, [p, q, r]
        for a, s in _steps(n):
            p = _moved(pos, a, -s)
            for q in (_moved(pos, a, s), _moved(pos, a, -2 * s)):  # between the two, or extrapolated
                if p in solved and q in solved:
                    return LINE, [p, q]
        for a, s in _steps(n):
            if _moved(pos, a, s) in solved:
                return NEIGHBOUR, [_moved(pos, a, s)]
        return FAR, [min(solved, key=lambda p: _steps_between(p, pos))]

    def _key(self, cid: str, slot: int) -> tuple:
        group, pos = self.index[cid]
        rank, _ = self._start(group, pos)
        if rank == COLD:  # a route no worker is on first; else the far end of the longest line
            # through a case in flight there (the workers then meet on that line), else the farthest
            flying = [p for g, p in self.flying.values() if g == group]
            lined = [-self.size[group][_differs(p, pos)] for p in flying if _differs(p, pos) is not None]
            return (rank, bool(flying), min(lined, default=0),
                    -min((_steps_between(p, pos) for p in flying), default=0), self.order[cid])
        last = self.last.get(slot)  # ties: the case nearest this worker's last one
        return rank, 0, 0, _steps_between(last[1], pos) if last and last[0] == group else 0, self.order[cid]

    def next(self, slot: int = 0):
        """The pending task ``slot`` runs next, with the optima it starts from; None: none left."""
        if not self.pending:
            return None
        # the best starts are next to finished cases; only where none is left, the rest
        candidates = self.frontier or self.pending
        cid = min(candidates, key=lambda c: self._key(c, slot))
        task = self.pending.pop(cid)
        self.frontier.discard(cid)
        group, pos = self.index[cid]
        starts = tuple(self.solved[group][p] for p in self._start(group, pos)[1])
        self.flying[slot] = self.last[slot] = (group, pos)
        return dataclasses.replace(task, starts=starts)

    def done(self, task, speed, slot: int = 0) -> None:
        """``task`` (run by ``slot``) finished; ``speed``: its optimum (None: not optimal)."""
        self.flying.pop(slot, None)
        if speed is None or task.case_id not in self.index:
            return
        group, pos = self.index[task.case_id]
        self.solved.setdefault(group, {})[pos] = (task.params, speed)
        for a, s in _steps(len(pos)):  # what this case now starts well: up to two steps away
            for place in (_moved(pos, a, s), _moved(pos, a, 2 * s)):
                self._touch(group, place)
            for b, t in _steps(len(pos)):
                if b != a:
                    self._touch(group, _moved(_moved(pos, a, s), b, t))

    def _touch(self, group, pos) -> None:
        cid = self.at.get((group, pos))
        if cid is not None and cid in self.pending:
            self.frontier.add(cid)

    def sequence(self) -> list:
        """Every pending task in the order one worker would run them, each as if finished
        when taken (no optima go with them: a single worker keeps its own)."""
        out = []
        while self.pending:
            task = self.next()
            self.done(task, ())
            out.append(dataclasses.replace(task, starts=()))
        return out


def _differs(p: tuple, q: tuple) -> int | None:
    """The one axis along which ``p`` and ``q`` differ (None: none, or more than one)."""
    axes = [a for a, (i, j) in enumerate(zip(p, q)) if i != j]
    return axes[0] if len(axes) == 1 else None


def _steps_between(p: tuple, q: tuple) -> int:
    return sum(abs(i - j) for i, j in zip(p, q))


__all__ = ["COLD", "FAR", "LINE", "NEIGHBOUR", "PARALLELOGRAM", "Planner", "grid_index"]
