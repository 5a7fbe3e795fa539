"""What happens at a stop: one home for the time the bus stands there and what it costs.

At every stop of a route the bus arrives, stands and leaves (docs/method.md, sections 7 and
9; docs/powertrains.md):

- it **dwells** for the route's dwell time (none at a halt at a red signal);
- on a **timetable** (``Route.keeps_timetable``: a recorded trip's, or a route with signals,
  whose timings run on its clock) it also **waits out** what the interval before leaves
  unused of its budget, at every stop but the first; a **halt at a red signal** is such a
  stop of the route (``Route.signal_stop``), where the wait lasts until the green start
  the budget before it ends at;
- while it stands, the **auxiliary load** drains the battery alone (the generator is off at
  standstill): ``Vehicle.dwell_battery_power_w`` (the chemical power that supplies it, loss
  included) times the standing time;
- the **payload** changes: what boards or alights there is on board over the next interval
  (``Route.payload_kg``, which the grid spreads on that interval's segments);
- where the route has a **charger** (``Route.chargers``, ``model/chargers.py``) and the
  powertrain's battery takes grid energy (``Powertrain.grid_charged``), it **charges** for
  the dwell less the connection time (``Vehicle.charge_delay_s``): never during a wait, whose
  length varies. Its energy is a source's (``assemble/chargers.py``); what the stop knows is
  the charger's power and the charging time. Within a stop, the battery is taken to drain
  first (the connection, a wait) and to charge last, so the lowest point is the arrival
  less everything standing drains but the charging time (``drain_before_charge_j``).

The standing time is affine in the segment times ``dt`` of the interval before a waiting
stop: ``dwell + T - sum dt``. :class:`StopEvents` gives it, and the battery energy it costs,
either at given segment times (the exact re-drive, the evaluation, the timetable of the
filtered cycle) or as its constant part with the coefficient of each ``dt`` (the assembly,
where ``dt`` are columns). The verification recomputes the same on purpose, from the route,
without this module (``socp/core/verify.py``), and so does the CVXPY peer.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .chargers import charging_time_s
from .grid import Grid
from .vehicle import Vehicle


@dataclass(frozen=True, eq=False)
class StopEvents:
    """What happens at each stop of a grid (arrays of one value per stop, SI)."""

    grid: Grid = field(repr=False)
    dwell_s: np.ndarray  # the route's dwell (0 at a halt at red)
    waiting: np.ndarray  # indices of the stops that wait out the budget of the interval before
    halt: np.ndarray  # bool: a halt at a red signal (a stop of the route, not of the line)
    payload_after_kg: np.ndarray  # on board when leaving (the next interval's payload; 0 at the last stop)
    standing_power_w: float  # chemical battery power while standing (the auxiliary load with its loss)
    # chargers (model/chargers.py): grid-side power per stop (0: none, or a battery that takes
    # no grid energy), how long it charges there, and whether all share one power to be found
    charger_w: np.ndarray | None = None
    charging_s: np.ndarray | None = None
    charger_common: bool = False
    charger_sizing: object = None  # model.chargers.ChargerSizing of the common power, if it is sized

    @property
    def charger_stops(self) -> np.ndarray:
        """Indices of the stops with a charger the battery takes energy from."""
        return np.zeros(0, dtype=np.int64) if self.charger_w is None else np.flatnonzero(self.charger_w > 0)

    def drain_before_charge_j(self, dt: np.ndarray | None = None) -> np.ndarray:
        """Battery energy (J) standing costs at each stop before its charge begins: all of
        it but the charging time (the battery's lowest point there is the arrival less this)."""
        out = self.battery_j(dt)
        if self.charging_s is not None:
            out = out - self.standing_power_w * self.charging_s
        return out

    def standing_s(self, dt: np.ndarray | None = None) -> np.ndarray:
        """How long the bus stands at each stop: its dwell and, at a waiting stop, the time
        the interval before leaves unused of its budget along segment times ``dt``
        (``dt=None``: the whole budget, the constant part of the affine standing time)."""
        out = self.dwell_s.astype(float).copy()
        waits = self.waiting
        if waits.size:
            budget = self.grid.budget_s[waits - 1]
            out[waits] += budget if dt is None else np.maximum(budget - self.grid.interval_sums(dt)[waits - 1], 0.0)
        return out

    def battery_j(self, dt: np.ndarray | None = None) -> np.ndarray:
        """Battery energy (chemical, J) standing at each stop costs (:meth:`standing_s`)."""
        return self.standing_power_w * self.standing_s(dt)

    def wait_segments(self, stop: int) -> np.ndarray:
        """Segments whose times a waiting stop's standing time falls with (coefficient -1):
        those of the interval that ends there."""
        return np.arange(self.grid.stop_nodes[stop - 1], self.grid.stop_nodes[stop])


def stop_events(grid: Grid, vehicle: Vehicle | None = None, timetable: bool | None = None) -> StopEvents:
    """The stops of ``grid`` for ``vehicle`` (none: no auxiliary drain). ``timetable``:
    whether the bus keeps its timetable (default: the route's ``keeps_timetable``)."""
    route = grid.route
    keeps = route.keeps_timetable if timetable is None else bool(timetable)
    n = grid.stop_nodes.size
    charger_w = charging = None
    if vehicle is not None and route.chargers is not None and vehicle.kind.grid_charged:
        charger_w = route.charger_w()
        charging = charging_time_s(grid.dwell_s, charger_w, vehicle.charge_delay_s)
        charger_w = np.where(charging > 0, charger_w, 0.0)  # a dwell shorter than the connection charges nothing
    return StopEvents(
        grid=grid, dwell_s=grid.dwell_s, halt=np.asarray(route.signal_stop, bool),
        waiting=np.arange(1, n) if keeps else np.zeros(0, dtype=np.int64),
        payload_after_kg=np.append(route.payload_kg, 0.0),
        standing_power_w=0.0 if vehicle is None else vehicle.dwell_battery_power_w,
        charger_w=charger_w, charging_s=charging,
        charger_common=bool(route.chargers is not None and route.chargers.common),
        charger_sizing=None if route.chargers is None else route.chargers.sizing,
    )


__all__ = ["StopEvents", "stop_events"]
