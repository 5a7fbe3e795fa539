"""What standing at the stops costs the battery, as the assembled problems take it.

``model/stops.py`` says what happens at each stop (dwell, the timetable's waits, the
auxiliary drain while standing); :class:`StopEnergy` turns it into the terms of the rows it
enters: a constant per stop (kJ); where the segment times are columns (the SCP problem),
the waits' driving-time part; and the terms of the problem's sources that change a stop's energy (a charger's,
``powertrains.Source.stop_terms``). Every row a stop's energy ``D`` enters holds ``+D``
(the battery dynamics after it, the window after it, the end floor or the cyclic closure,
the objective): its constant goes to the right-hand side and :meth:`StopEnergy.add` writes
its variable part. A wait's is ``-P`` times the driving time of the interval before: the sum
of its dt columns, or, where the SCP found them slack (``core/scp.py``), a column ``tau`` of
its own (``layout.ScpLayout.wait_s``), a lower bound of the true time by tangents
(``scp_problem.wait_rows``). The dt bound the true time from above: tight where time costs
(idle fuel, auxiliary energy), but where the battery pays for the wait and its window binds,
a slack time cone shortens the wait on paper.
Sources the stops themselves bring (``StopEnergy.sources``: the route's chargers,
``chargers.py``) join the powertrain's in the layout.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model import Grid, Vehicle
from ..model.stops import StopEvents, stop_events
from ..model.units import KJ
from .chargers import stop_chargers
from .csc import Triplets


@dataclass(eq=False)
class StopEnergy:
    """The battery energy standing at each stop costs (kJ): ``per_stop_kj`` its constant part
    (the whole wait where ``variable``), ``per_segment_kj`` the ``c_k`` of ``layout.py`` (a
    stop's energy on the segment leaving it; the cyclic closure adds the last stop's to the
    last segment)."""

    events: StopEvents
    per_stop_kj: np.ndarray
    per_segment_kj: np.ndarray
    variable: bool  # the waits' driving time is on columns (dt, or ``layout.ScpLayout.wait_s``)
    charging: np.ndarray  # bool per stop: a source's columns change its energy
    cyclic: bool
    sources: tuple = ()  # sources the stops bring (joining the powertrain's in the layout)
    terms: dict = field(default_factory=dict)  # stop -> [(columns, coefficients)], set by ``bind``
    before_charge_kj: np.ndarray | None = None  # per stop: the constant part of what standing drains before a charge

    @property
    def segment_active(self) -> np.ndarray:
        """Per segment: the energy of the stop it leaves (the last stop's on the cyclic
        closure's last segment) is not zero, so F_B keeps a column there (``layout.py``)."""
        on = self.per_segment_kj != 0
        stops = self.events.grid.stop_nodes
        on[stops[:-1][self.charging[:-1]]] = True
        if self.cyclic and self.charging[-1]:
            on[-1] = True
        return on

    def counts(self, stop: int) -> bool:
        """Whether rows after ``stop`` are needed: standing there costs, or a source charges."""
        return bool(self.per_stop_kj[stop] > 0 or self.charging[stop])

    def bind(self, ctx) -> None:
        """Collect the stop terms of the problem's sources (``ctx.lay.sources``)."""
        self.terms = {}
        for source in ctx.lay.sources:
            for stop, cols, coef in source.stop_terms(ctx, ctx.lay.own):
                self.terms.setdefault(int(stop), []).append((np.asarray(cols), np.asarray(coef, dtype=float)))

    def add(self, t: Triplets, lay, row: int, stop: int, sign: float = 1.0, sources: bool = True) -> None:
        """Write the variable part of stop ``stop``'s energy into ``row`` (``sign`` -1: a row
        that holds ``-D``, an upper bound; ``sources=False``: only what standing drains, not
        the sources' terms)."""
        if row < 0:
            return
        for cols, coef in self.terms.get(stop, ()) if sources else ():
            t.add(np.full(np.size(cols), row), cols, sign * coef)
        cols = self.wait_columns(lay, stop)
        if cols.size:
            t.add(np.full(cols.size, row), cols, -sign * self.events.standing_power_w / 1e3)

    def at(self, x: np.ndarray, lay, sources: bool = True) -> np.ndarray:
        """Each stop's energy (kJ) at a solution ``x`` (``sources=False``: only standing's)."""
        out = self.per_stop_kj.copy()
        for stop, parts in self.terms.items() if sources else ():
            for cols, coef in parts:
                out[stop] += float(np.dot(coef, x[cols]))
        for stop in self.events.waiting:
            out[stop] -= self.events.standing_power_w / 1e3 * float(np.sum(x[self.wait_columns(lay, stop)]))
        return out

    def add_to_objective(self, q: np.ndarray, lay, stop: int, weight: float) -> None:
        """Add ``weight`` times the variable part of stop ``stop``'s energy to ``q``."""
        for cols, coef in self.terms.get(stop, ()):
            q[cols] += weight * coef
        q[self.wait_columns(lay, stop)] -= weight * self.events.standing_power_w / 1e3

    def wait_columns(self, lay, stop: int) -> np.ndarray:
        """The columns whose sum is the driving time ``stop``'s wait falls with (none where it
        does not wait, its driving time is known, or nothing drains): its ``tau`` where the
        layout has one (``ScpLayout.wait_s``), else the dt of the interval before."""
        if not self.variable or not self.events.standing_power_w or stop not in self.events.waiting:
            return np.zeros(0, dtype=np.int64)
        if lay.wait_s is not None and lay.wait_s[stop] >= 0:
            return lay.wait_s[stop:stop + 1]
        return lay.dt[self.events.wait_segments(stop)]

    def cone_slack_s(self, x: np.ndarray, lay, dt_exact_s: np.ndarray) -> np.ndarray:
        """Per stop whose wait is counted on dt columns: how much longer they make the
        interval before than its exact time ``dt_exact_s`` (the time cones' slack, which
        shortens that wait on paper); 0 elsewhere."""
        out = np.zeros(self.per_stop_kj.size)
        for stop in self.events.waiting:
            on_tau = lay.wait_s is not None and lay.wait_s[stop] >= 0
            if self.wait_columns(lay, stop).size and not on_tau:
                segs = self.events.wait_segments(stop)
                out[stop] = float(np.sum(x[lay.dt[segs]]) - np.sum(dt_exact_s[segs]))
        return out


    def shortened_matters(self, x: np.ndarray, lay, slack_s: np.ndarray, stop_nodes: np.ndarray,
                          floor_j: float, end_floor_j: float) -> np.ndarray:
        """Per stop: does the wait that ``slack_s`` (``cone_slack_s``) shortens on paper reach
        the battery's checks? With a cyclic closure (the charge balance, an equality), always.
        Else where the battery, lowered from that stop on by the energy all those waits hide
        (``P slack``), would fall below ``floor_j`` (J) on arrival at a node or at a stop's
        lowest point (standing drains first, a charger's charge last), or below ``end_floor_j``
        after the last stop; where it keeps above, only the SCP's own figure was optimistic,
        and the exact re-drive reports the true one."""
        hidden_j = self.events.standing_power_w * np.maximum(slack_s, 0.0)
        if self.cyclic or not hidden_j.any():
            return hidden_j > 0
        e = lay.battery_on_arrival_j(x)
        low = e[stop_nodes] - self.at(x, lay, sources=False) * KJ
        end = e[stop_nodes[-1]] - self.at(x, lay)[-1] * KJ
        out = np.zeros(hidden_j.size, dtype=bool)
        for stop in np.flatnonzero(hidden_j):
            margin = min(float(np.min(e[stop_nodes[stop] + 1:], initial=np.inf)), float(np.min(low[stop:]))) - floor_j
            out[stop] = min(margin, end - end_floor_j) < hidden_j.sum()
        return out


def stop_energy(grid: Grid, vehicle: Vehicle, sources=(), dt: np.ndarray | None = None) -> StopEnergy:
    """The stops' energy for ``vehicle`` on ``grid``, with the powertrain's ``sources`` (those
    that charge at stops say where): at known segment times ``dt`` (a fixed speed: constants
    only), or with the waits' driving time on dt columns (``dt=None``)."""
    events = stop_events(grid, vehicle)
    per_stop = events.battery_j(dt) / KJ
    seg = np.zeros(grid.n_segments)
    seg[grid.stop_nodes[:-1]] = per_stop[:-1]
    if vehicle.charge_sustaining:  # the cyclic closure
        seg[-1] += per_stop[-1]
    own = stop_chargers(events)  # the stops' own sources: the route's chargers
    charging = np.zeros(per_stop.size, dtype=bool)
    for source in (*sources, *own):
        charging[np.asarray(source.charging_stops(grid), dtype=np.int64)] = True
    return StopEnergy(events, per_stop, seg, variable=dt is None, charging=charging,
                      cyclic=vehicle.charge_sustaining, sources=own,
                      before_charge_kj=events.drain_before_charge_j(dt) / KJ)


__all__ = ["StopEnergy", "stop_energy"]
