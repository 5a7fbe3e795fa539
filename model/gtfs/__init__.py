"""A GTFS trip as a route (``socp gtfs``): every stop of the trip a stop of the route, at
its position along the trip's shape (``shape.py``), its timetable as arrive-by times and
dwells (``schedule.py``), a speed limit the feed does not have, no grade (GTFS has none).
Read with the standard library only (``feed.py``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..route import Route
from ..units import KMH
from .feed import Feed, StopTime, Trip, parse_time_s, read_trip
from .schedule import MINUTE_ROUNDING_S, Schedule, clock, trip_schedule
from .shape import OFFSET_NOTE_M, Placement, place_stops

DEFAULT_DWELL_S = 15.0
DEFAULT_SPEED_LIMIT_KMH = 50.0


@dataclass(frozen=True, eq=False)
class GtfsRoute:
    """A trip of a feed made a route, with what the route file says about its making."""

    route: Route
    trip: Trip
    placement: Placement
    schedule: Schedule
    speed_limit_kmh: float
    dwell_s: float
    notes: list[str] = field(default_factory=list)

    def stop_comments(self) -> list[str]:
        """One line per stop for the route file: its GTFS id and printed time."""
        out = []
        for st, printed in zip(self.trip.stops, self.schedule.printed_s):
            t = st.arrival_s if st.arrival_s is not None else st.departure_s
            when = clock(t) if t is not None else "no time (between timepoints)"
            extra = ", nobody boards or alights" if st.no_service else ""
            out.append(f"stop_id {st.stop_id}, sequence {st.sequence}: {when}{extra}")
        return out


def trip_route(path, trip_id: str, dwell_s: float = DEFAULT_DWELL_S,
               speed_limit_kmh: float = DEFAULT_SPEED_LIMIT_KMH) -> GtfsRoute:
    """The route of trip ``trip_id`` of the GTFS feed at ``path`` (a .zip or a folder)."""
    if not (speed_limit_kmh > 0 and np.isfinite(speed_limit_kmh)):
        raise InputError(f"the speed limit must be a number > 0 km/h, got {speed_limit_kmh:g}")
    trip = read_trip(path, trip_id)
    where = f"{trip.feed}: trip {trip_id!r}"
    try:
        placed = place_stops([s.lat for s in trip.stops], [s.lon for s in trip.stops],
                             [s.shape_dist for s in trip.stops], trip.shape_lat, trip.shape_lon, trip.shape_dist)
    except InputError as exc:
        raise InputError(f"{where}, shape {trip.shape_id!r}: {exc}") from None
    sched = trip_schedule(trip.stops, dwell_s)
    pos = np.round(placed.position_m - placed.position_m[0], 1)
    # short, for titles and tables: the route's short name and headsign (the trip id is in the notes)
    name = f"{trip.short_name} to {trip.headsign}" if trip.headsign else trip.short_name
    n = len(trip.stops)
    try:
        route = Route(stop_positions_m=pos, budget_s=np.full(n - 1, np.inf), dwell_s=sched.dwell_s,
                      arrive_by_s=sched.arrive_by_s, speed_limit_positions_m=[0.0],
                      speed_limit_mps=[speed_limit_kmh * KMH], name=f"GTFS {name}", source=where)
    except InputError as exc:
        raise InputError(f"{exc} (a smaller dwell_s leaves more time to drive)", option="dwell_s") from None
    notes = [f"From GTFS: trip {trip_id} of {trip.feed}" + (f" ({trip.agency})" if trip.agency else ""),
             f"{trip.route_name}" + (f", headsign '{trip.headsign}'" if trip.headsign else "")
             + f", leaving {clock(sched.departure_s)}: time 0 of arrive_by_s"]
    how = {"projected": f"projected onto shape {trip.shape_id} in order (the choice of all stops together)",
           "shape_dist_traveled": f"shape_dist_traveled along shape {trip.shape_id}",
           "straight lines": "straight lines between the stops"}[placed.method]
    notes.append(f"Positions: {how}, {pos[-1] / 1e3:.3f} km from the first stop to the last")
    if placed.note:
        notes.append(f"  ({placed.note})")
    if placed.method == "projected":
        worst = int(np.argmax(placed.offset_m))
        notes.append(f"  stops {np.median(placed.offset_m):.1f} m from the shape (median), at most "
                     f"{placed.offset_m[worst]:.1f} m ({trip.stops[worst].name or trip.stops[worst].stop_id})"
                     + (f"; {placed.backwards_if_nearest} stop(s) whose nearest point alone would not have lain ahead "
                        f"of the stop before" if placed.backwards_if_nearest else ""))
        if placed.offset_m[worst] > OFFSET_NOTE_M:
            notes.append(f"  check that stop: farther than {OFFSET_NOTE_M:g} m from the trip's shape")
    timed = np.isfinite(sched.arrive_by_s)
    notes.append(f"Schedule: arrive_by_s at the {int(timed.sum())} stops with a time, no interval budgets (max_time_s)"
                 + (f"; {n - 1 - int(timed[1:].sum())} stop(s) without a time (between timepoints)"
                    if n - 1 - int(timed[1:].sum()) else ""))
    if sched.allowance_s:
        notes.append(f"  times in whole minutes: each arrive_by_s is the printed arrival + {sched.allowance_s:g} s "
                     f"(the end of its minute), the first departure at the start of its minute")
    else:
        notes.append("  times to the second: arrive_by_s is the printed arrival, no rounding allowed")
    given = int(sched.dwell_from_feed.sum())
    default = int(np.sum((sched.dwell_s > 0) & ~sched.dwell_from_feed))
    notes.append(f"Dwell: {dwell_s:g} s where the feed gives none ({default} stops), taken out of the timetable, not "
                 f"added to it" + (f"; {given} stop(s) from the feed (departure after arrival)" if given else "")
                 + "; 0 at the first and last stop" + ("" if not any(s.no_service for s in trip.stops)
                                                       else " and where nobody boards or alights"))
    notes.append(f"Speed limit: {speed_limit_kmh:g} km/h everywhere (GTFS has none); no grade (GTFS has none)")
    return GtfsRoute(route=route, trip=trip, placement=placed, schedule=sched, speed_limit_kmh=float(speed_limit_kmh),
                     dwell_s=float(dwell_s), notes=notes)


__all__ = ["DEFAULT_DWELL_S", "DEFAULT_SPEED_LIMIT_KMH", "MINUTE_ROUNDING_S", "Feed", "GtfsRoute", "Placement",
           "Schedule", "StopTime", "Trip", "parse_time_s", "place_stops", "read_trip", "trip_route", "trip_schedule"]
