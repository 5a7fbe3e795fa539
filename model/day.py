"""A day of service (docs/method.md, section 10): a block of trips, with layovers at the terminals and
chargers there, driven as one route.

A day file (TOML; README, *A day of trips*)::

    name = "Line 7, block 3"
    vehicle = "vehicles/battery_electric_bus.toml"   # or a [vehicle] table (its keys, on a
                                 # vehicle file given as file = "..."); paths are the day file's
    ds = 10.0
    repeat = 8                   # the list of trips below, driven this many times
    [[trips]]
    route = "line7.toml"         # a route file or a bundled line, or cycle = "braunschweig"
    layover_s = 600.0            # standing at the trip's last stop before the next trip
    charger_kw = 150.0           # a charger there during the layover (0 or absent: none)
    [trips.filter]               # a cycle's options, as socp filter's (speed_margin_kmh, ...)

The battery state chains through the day: the whole day is one optimisation over one route,
the trips' routes joined end to start (:meth:`Day.joined`). Each trip keeps its stops,
budgets, limits, grade and payload; the last stop of a trip and the first of the next are
one stop of the joined route, where the bus stands for the trip's last dwell, the layover
and the next trip's first dwell (a stop of fixed length, no budget of its own). A charger
there (the layover's ``charger_kw``, else the route's own at either stop) charges over that
standing time less the connection time (``charge_delay_s``, a vehicle key).

Where a trip ends on another grade than the next begins, the joined grade steps within
``GRADE_STEP_M`` after the terminal (a route's grade is continuous): the first segment of
the next trip sees both grades in its limits, conservatively. Routes with traffic signals,
with ``arrive_by_s`` times, and days that mix timetabled trips (recorded cycles) with
route files are refused, each in one line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .toml_keys import check_keys, read_toml, unknown_key_error
from .chargers import Chargers
from .cycle import CycleOptions, cycles_to_route, read_stops, resolve_cycle
from .errors import InputError
from .resources import bundled_cycles, bundled_lines
from .route import MAX_TIME_S, Route, load_route
from .vehicle import Vehicle, load_vehicle, vehicle_from_mapping

DAY_KEYS = ("name", "description", "vehicle", "ds", "repeat", "trips")
TRIP_KEYS = ("route", "cycle", "name", "layover_s", "charger_kw", "filter")
# a cycle's options under [trips.filter]: CycleOptions' fields, and a stops CSV
FILTER_KEYS = ("standstill_kmh", "min_standstill_s", "envelope_m", "speed_margin_kmh", "speed_cap_kmh", "time_margin",
               "grade_window_m", "stops")
GRADE_STEP_M = 1e-3  # where a trip's end grade differs from the next trip's start grade
MAX_TRIPS = 200


@dataclass(frozen=True, eq=False)
class Trip:
    """One trip of a day: its route, what the bus does after it at the terminal."""

    route: Route
    label: str
    layover_s: float = 0.0  # standing at the route's last stop before the next trip
    charger_w: float = 0.0  # grid-side power of a charger there during the layover (0: none)

    def __post_init__(self) -> None:
        w = f"trip '{self.label}'"
        for name, value, unit in (("layover_s", self.layover_s, "s"), ("charger_kw", self.charger_w / 1e3, "kW")):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise InputError(f"{w}: {name} must be a number >= 0 ({unit}), got {value!r}")
        if self.layover_s > MAX_TIME_S:
            raise InputError(f"{w}: layover_s {self.layover_s:g} s is more than a day")
        if self.route.signals is not None:
            raise InputError(f"{w}: a route with traffic signals cannot be a trip of a day yet (socp run and socp "
                             f"filter choose the signals' windows); leave out its [[signals]]")
        if getattr(self.route, "arrive_by_s", None) is not None:
            raise InputError(f"{w}: a route with arrive_by_s times cannot be a trip of a day yet; give its intervals "
                             f"max_time_s budgets")


@dataclass(frozen=True, eq=False)
class JoinedDay:
    """The day as one route: ``route``, and where each trip lies on it."""

    route: Route
    day: "Day" = field(repr=False)
    first_stop: np.ndarray  # (n_trips + 1,) joined stop index where each trip starts; the last: the day's last stop
    offset_m: np.ndarray  # (n_trips,) each trip's first stop on the joined route's axis

    @property
    def layover_stops(self) -> np.ndarray:
        """The joined stop of each terminal between two trips (after trip i, i < n - 1)."""
        return self.first_stop[1:-1]

    def trip_at(self, position_m: float) -> tuple[int, float]:
        """(trip index, position on that trip's own route axis) of a position of the joined
        route; a terminal between two trips belongs to the trip that ends there."""
        i = int(np.clip(np.searchsorted(self.offset_m, position_m, side="left") - 1, 0, self.offset_m.size - 1))
        route = self.day.trips[i].route
        return i, float(position_m - self.offset_m[i] + route.stop_positions_m[0])


@dataclass(frozen=True, eq=False)
class Day:
    """A day of trips (``trips``: in the order driven, ``repeat`` already expanded)."""

    trips: tuple
    name: str = "day"
    vehicle: Vehicle | None = None  # the day file's (None: give one to the solve)
    ds_m: float | None = None  # the day file's node spacing (None: the solve's default)
    source: str = ""

    def __post_init__(self) -> None:
        trips = tuple(self.trips)
        object.__setattr__(self, "trips", trips)
        w = f"day '{self.name}'"
        if not trips:
            raise InputError(f"{w}: no trips")
        if len(trips) > MAX_TRIPS:
            raise InputError(f"{w}: {len(trips)} trips; at most {MAX_TRIPS} make sense for a day")
        timed = {bool(t.route.keeps_timetable) for t in trips}
        if len(timed) > 1:
            raise InputError(f"{w}: it mixes recorded cycles (which keep their timetable) with route files; a day "
                             f"is one or the other for now")

    @property
    def n_trips(self) -> int:
        return len(self.trips)

    def joined(self, charger_w: float | None = None, common: bool = False, sizing=None) -> JoinedDay:
        """The day as one route. ``charger_w``: every charger of the day (a layover's or a
        stop's with a power > 0) at this power instead of its own; ``common``: they share
        one power to be found; ``sizing`` (a ``ChargerSizing``): that power sized at a price
        (``model/chargers.py``)."""
        return _join(self, charger_w, common, sizing)

    def charger_count(self) -> int:
        """The chargers of the day (a layover's or a stop's with a power > 0)."""
        chargers = self.joined().route.chargers
        return 0 if chargers is None else chargers.n


def _join(day: Day, charger_w: float | None, common: bool, sizing=None) -> JoinedDay:
    trips = day.trips
    stops, budget, dwell, payload = [], [], [], []
    lim_pos, lim_val, min_pos, min_val, g_pos, g_val = [], [], [], [], [], []
    any_min = any(t.route.speed_min_mps is not None for t in trips)
    any_grade = any(t.route.grade_positions_m is not None for t in trips)
    charger_pos, charger_p = [], []
    first_stop, offsets = [0], []
    off = 0.0
    previous_grade = None
    layover_charger = False  # the terminal before this trip has the layover's charger
    for i, trip in enumerate(trips):
        r = trip.route
        first, last = float(r.stop_positions_m[0]), float(r.stop_positions_m[-1])
        shift = lambda p, first=first, off=off: (np.asarray(p, float) - first) + off  # noqa: E731
        offsets.append(off)
        s = shift(r.stop_positions_m)
        own = r.charger_w()
        if i == 0:
            stops.append(s)
            dwell.append(r.dwell_s.copy())
            charger_p.append(own.copy())
        else:
            stops.append(s[1:])
            dwell[-1][-1] += r.dwell_s[0]  # the terminal: last dwell + layover (added below) + first dwell
            if not layover_charger:  # else the layover's charger stands there
                charger_p[-1][-1] = max(charger_p[-1][-1], own[0])
            dwell.append(r.dwell_s[1:].copy())
            charger_p.append(own[1:].copy())
        if i < len(trips) - 1:
            dwell[-1][-1] += trip.layover_s
            layover_charger = trip.charger_w > 0
            if layover_charger:
                charger_p[-1][-1] = trip.charger_w
        budget.append(r.budget_s)
        payload.append(r.payload_kg)
        end = shift(last)
        inner = lambda pos: (pos > first) & (pos < last)  # noqa: E731
        # speed limits: the one in force at the first stop from the trip's start, then its own steps
        at_first = r.speed_limit_at(np.array([first]))[0]
        keep = inner(r.speed_limit_positions_m)
        lim_pos += [np.array([off]), shift(r.speed_limit_positions_m[keep])]
        lim_val += [np.array([at_first]), r.speed_limit_mps[keep]]
        if any_min:
            if r.speed_min_mps is None:
                min_pos.append(np.array([off]))
                min_val.append(np.zeros(1))
            else:
                j = np.searchsorted(r.speed_min_positions_m, first, side="right") - 1
                keep = inner(r.speed_min_positions_m)
                min_pos += [np.array([off]), shift(r.speed_min_positions_m[keep])]
                min_val += [np.array([r.speed_min_mps[j] if j >= 0 else 0.0]), r.speed_min_mps[keep]]
        if any_grade:
            g0, g1 = (float(x) for x in r.grade_at(np.array([first, last])))
            pts, vals = [], []
            if previous_grade is None:
                pts.append(off)
                vals.append(g0)
            elif g0 != previous_grade:  # a step: within GRADE_STEP_M after the terminal
                pts.append(off + GRADE_STEP_M)
                vals.append(g0)
            if r.grade_positions_m is not None:
                keep = inner(r.grade_positions_m) & (r.grade_positions_m > first + 2 * GRADE_STEP_M)
                pts += list(shift(r.grade_positions_m[keep]))
                vals += list(r.grade_percent[keep])
            pts.append(float(end))
            vals.append(g1)
            g_pos.append(np.array(pts))
            g_val.append(np.array(vals))
            previous_grade = g1
        off = float(end)
        first_stop.append(first_stop[-1] + r.stop_positions_m.size - 1)
    pos = np.concatenate(stops)
    power = np.concatenate(charger_p)
    if charger_w is not None:
        power = np.where(power > 0, float(charger_w), 0.0)
    chargers = Chargers(pos, power, common=common or sizing is not None, sizing=sizing) if np.any(power > 0) else None
    route = Route(
        stop_positions_m=pos, budget_s=np.concatenate(budget), dwell_s=np.concatenate(dwell),
        payload_kg=np.concatenate(payload),
        speed_limit_positions_m=np.concatenate(lim_pos), speed_limit_mps=np.concatenate(lim_val),
        speed_min_positions_m=np.concatenate(min_pos) if any_min else None,
        speed_min_mps=np.concatenate(min_val) if any_min else None,
        grade_positions_m=np.concatenate(g_pos) if any_grade else None,
        grade_percent=np.concatenate(g_val) if any_grade else None,
        timetable=bool(trips[0].route.keeps_timetable), chargers=chargers, name=day.name, source=day.source,
    )
    return JoinedDay(route=route, day=day, first_stop=np.array(first_stop), offset_m=np.array(offsets))


def _number(value, key: str, where: str, lo: float = 0.0, integer: bool = False):
    ok = not isinstance(value, bool) and isinstance(value, int if integer else (int, float))
    if not ok or not math.isfinite(value) or value < lo:
        kind = "an integer" if integer else "a number"
        raise InputError(f"{where}: {key} must be {kind} >= {lo:g}, got {value!r}")
    return value


def _path(value, base: Path) -> Path:
    p = Path(value).expanduser()
    return p if p.is_absolute() else base / p


def _trip_route(table: dict, base: Path, where: str) -> tuple[Route, str]:
    """The route of a [[trips]] table: a route file or bundled line, or a recorded cycle
    made a route as ``socp filter`` makes it (options in [trips.filter])."""
    if ("route" in table) == ("cycle" in table):
        raise InputError(f"{where}: give one of route (a route file or bundled line) or cycle (a recorded cycle)")
    if "route" in table:
        name = table["route"]
        if not isinstance(name, str):
            raise InputError(f"{where}: route must be a file name, got {name!r}")
        if "filter" in table:
            raise InputError(f"{where}: [trips.filter] is for a cycle; a route file has its own limits and budgets")
        path = _path(name, base)
        if not path.exists() and name in bundled_lines():
            path = bundled_lines()[name]
        elif not path.exists() and name in bundled_cycles():
            raise InputError(f"{where}: '{name}' is a bundled cycle: write cycle = \"{name}\"")
        return load_route(path), table.get("name", name)
    name = table["cycle"]
    if not isinstance(name, str):
        raise InputError(f"{where}: cycle must be a bundled cycle's name or a CSV file, got {name!r}")
    options = table.get("filter", {})
    if not isinstance(options, dict):
        raise InputError(f"{where}: [trips.filter] must be a table")
    for key in options:
        if key not in FILTER_KEYS:
            raise unknown_key_error(key, FILTER_KEYS, f"{where} [filter]")
    stops = dwell = None
    if "stops" in options:
        stops, dwell = read_stops(_path(options["stops"], base))
    values = {k: v for k, v in options.items() if k != "stops"}
    for key, value in values.items():
        if key != "speed_cap_kmh" or value is not None:
            _number(value, key, f"{where} [filter]", lo=-math.inf)
    opts = CycleOptions(**{k: float(v) for k, v in values.items()})
    cycle = resolve_cycle(name if name in bundled_cycles() else _path(name, base))
    return cycles_to_route([cycle], stops, dwell, opts).route, table.get("name", cycle.name)


def day_from_mapping(data: dict, base_dir: str | Path = ".", where: str = "day") -> Day:
    """A day from the keys of a day file (module docstring); relative paths are ``base_dir``'s."""
    base = Path(base_dir)
    check_keys(data, DAY_KEYS, where)
    trips = data.get("trips")
    if not isinstance(trips, list) or not trips:
        raise InputError(f"{where}: needs at least one [[trips]] table")
    repeat = _number(data.get("repeat", 1), "repeat", where, lo=1, integer=True)
    vehicle = data.get("vehicle")
    if isinstance(vehicle, str):
        vehicle = load_vehicle(_path(vehicle, base))
    elif isinstance(vehicle, dict):  # its keys, on a vehicle file given as ``file`` (else the default bus)
        keys = dict(vehicle)
        file = keys.pop("file", None)
        if file is not None and not isinstance(file, str):
            raise InputError(f"{where} [vehicle]: file must be a vehicle file's name, got {file!r}")
        on = None if file is None else load_vehicle(_path(file, base))
        vehicle = vehicle_from_mapping(keys, where=f"{where} [vehicle]", base=on)
    elif vehicle is not None:
        raise InputError(f"{where}: vehicle must be a file name or a [vehicle] table, got {vehicle!r}")
    ds = data.get("ds")
    if ds is not None and not (_number(ds, "ds", where) > 0):
        raise InputError(f"{where}: ds must be > 0 m, got {ds!r}")
    listed = []
    for k, table in enumerate(trips):
        w = f"{where}: trips[{k}]"
        if not isinstance(table, dict):
            raise InputError(f"{w}: must be a table")
        for key in table:
            if key not in TRIP_KEYS:
                raise unknown_key_error(key, TRIP_KEYS, w)
        route, label = _trip_route(table, base, w)
        layover = float(_number(table.get("layover_s", 0.0), "layover_s", w))
        charger = float(_number(table.get("charger_kw", 0.0), "charger_kw", w))
        listed.append(Trip(route=route, label=str(label), layover_s=layover, charger_w=charger * 1e3))
    return Day(trips=tuple(listed) * int(repeat), name=str(data.get("name", "day")), vehicle=vehicle,
               ds_m=None if ds is None else float(ds), source=where)


def load_day(path: str | Path) -> Day:
    """Read a day file (TOML, module docstring)."""
    path = Path(path)
    return day_from_mapping(read_toml(path, "day"), base_dir=path.resolve().parent, where=str(path))


def with_trips(day: Day, trips) -> Day:
    """The same day with other trips (e.g. one trip alone)."""
    return replace(day, trips=tuple(trips))


__all__ = ["DAY_KEYS", "Day", "GRADE_STEP_M", "JoinedDay", "TRIP_KEYS", "Trip", "day_from_mapping", "load_day",
           "with_trips"]
