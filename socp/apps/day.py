"""A day of service as one optimisation (``socp day``; docs/method.md, section 10; ``model/day.py``).

The trips of a day are joined into one route (``Day.joined``), so that the battery state
chains through the day and the bus drives economically where a charger is weak or absent:
one SCP solve, verified exactly like any other. :func:`solve_day` solves it and reports each
trip; with ``min_charger`` it first finds the smallest power every charger of the day can
have in common for the day to be feasible.

The smallest charger is one more variable of the same convex problem (the charged energy is
linear in the power for a fixed charging time): ``G_c <= P t_c`` at every charger, ``P``
minimised first, then the energy (``assemble/chargers.py``). Its exact re-drive gives the
power, and the day it drives is the day at that power: with the power a variable the problem
keeps its interior (a day at a fixed power exactly that has none: Clarabel needed 140
interior-point iterations a solve at 1.001 times it, 34-38 here). Should the minimiser fail,
a bisection over days driven at fixed powers finds the power within 1 % instead (and says so).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InfeasibleError, InputError, ScheduleError, SocpError
from ..model import Vehicle, make_grid
from ..model.day import Day, JoinedDay
from ..model.stops import stop_events
from ..model.units import KWH_J
from ..core.api import DEFAULT_DS_M
from .solve import solve
from ..core.chargers import charger_stops
from ..core.reference import check_schedule
from ..core.result import Result
from ..core.scp import DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS, ScpSolver
from ..core.start import Start

BISECTION_TOLERANCE = 0.01  # the fallback's: within 1 % of the power


@dataclass
class DayResult:
    """A day solved: the joined route's result and the day's figures per trip (kWh, s)."""

    day: Day
    joined: JoinedDay = field(repr=False)
    result: Result = field(repr=False)
    solve_time_s: float  # every solve the answer needed (the smallest charger's too)
    min_charger_w: float | None = None  # --min-charger: the smallest common power found
    charger_w: float | None = None  # the power every charger had (None: each its own)
    min_charger_method: str = ""  # "convex" or "bisection"
    notes: list[str] = field(default_factory=list)
    one_trip_time_s: float | None = None  # the first trip solved alone, for comparison
    reference_time_s: float = 0.0  # of solve_time_s: the trips solved alone for the first reference
    _sensitivities: dict | None = field(default=None, repr=False, init=False)

    @property
    def ok(self) -> bool:
        return self.result.ok

    def _stops_j(self) -> dict[str, np.ndarray]:
        """Per joined stop: battery on arrival, leaving, lowest (before a charge), and what
        the chargers drew and gave at the terminals (J)."""
        res, g, veh = self.result, self.result.grid, self.result.vehicle
        ev = res.optimum
        e = ev.battery_j
        k = g.stop_nodes
        after = np.empty(k.size)
        after[:-1] = e[k[:-1] + 1] + ev.f_b_n[k[:-1]] * g.ds_m[k[:-1]]
        after[-1] = ev.verification.battery_end_j
        grid_j = np.zeros(k.size)
        where, _, t_c = charger_stops(g.route, veh)
        if where.size:
            grid_j[where] = ev.own["charger_grid_energy_j"]
        events = stop_events(g, veh)
        standing = events.standing_s(ev.verification.time_s)
        charging = np.zeros(k.size)
        charging[where] = t_c
        low = np.where(charging > 0, e[k] - events.standing_power_w * (standing - charging), after)
        return {"arrival": e[k], "after": after, "low": np.minimum(low, after), "grid": grid_j,
                "charged": veh.charger_efficiency * grid_j, "standing_s": standing}

    def trip_rows(self) -> list[dict]:
        """One row per trip: its battery start (leaving its first stop; the day's start for
        the first), end (after its layover; the day's end for the last), energy used (start
        less end plus everything charged on the trip and at its layover), the layover's
        grid and charged energy, kWh/km and driving time."""
        j, g, ev = self.joined, self.result.grid, self.result.optimum
        st = self._stops_j()
        n = self.day.n_trips
        dt = ev.verification.time_s
        rows = []
        for i, trip in enumerate(self.day.trips):
            a, b = int(j.first_stop[i]), int(j.first_stop[i + 1])
            start = float(ev.battery_j[0]) if i == 0 else float(st["after"][a])
            end = float(st["after"][b])
            own = np.arange(a if i == 0 else a + 1, b + 1)  # its stops, the terminal after it included
            charged = float(np.sum(st["charged"][own]))
            segs = slice(int(g.stop_nodes[a]), int(g.stop_nodes[b]))
            nodes = np.arange(int(g.stop_nodes[a]), int(g.stop_nodes[b]) + 1)
            used = start - end + charged
            lowest = min(float(np.min(ev.battery_j[nodes])), float(np.min(st["low"][own])))
            layover = i < n - 1
            rows.append({
                "trip": i + 1, "route": trip.label, "distance_km": trip.route.length_m / 1e3,
                "battery_energy_start_kwh": start / KWH_J, "battery_energy_end_kwh": end / KWH_J,
                "battery_energy_used_kwh": used / KWH_J,
                "stop_charged_energy_kwh": (charged - (float(st["charged"][b]) if layover else 0.0)) / KWH_J,
                "layover_s": trip.layover_s if layover else 0.0,
                "layover_grid_energy_kwh": float(st["grid"][b]) / KWH_J if layover else 0.0,
                "layover_charged_energy_kwh": float(st["charged"][b]) / KWH_J if layover else 0.0,
                "energy_kwh_per_km": used / KWH_J / (trip.route.length_m / 1e3),
                "driving_time_s": float(np.sum(dt[segs])),
                "battery_energy_lowest_kwh": lowest / KWH_J,
            })
        return rows

    def summary(self, sensitivities: bool = True) -> dict:
        """The day's figures and its trips (``trips``); ``sensitivities`` (:meth:`sensitivities`,
        a few seconds on a day of 8 trips) unless told not."""
        res = self.result
        rows = self.trip_rows()
        st = self._stops_j()
        ev = res.optimum
        start, end = float(ev.battery_j[0]), float(ev.verification.battery_end_j)
        charged = float(np.sum(st["charged"]))
        out = {
            "day": self.day.name, "trips_count": self.day.n_trips, "status": res.status,
            "converged": res.converged, "verified": res.verified, "iterations": res.iterations,
            "distance_km": res.grid.length_m / 1e3, "nodes": res.grid.n_nodes,
            "battery_energy_start_kwh": start / KWH_J, "battery_energy_end_kwh": end / KWH_J,
            "battery_energy_used_kwh": (start - end + charged) / KWH_J,
            "charged_energy_kwh": charged / KWH_J, "grid_energy_kwh": float(np.sum(st["grid"])) / KWH_J,
            "battery_energy_lowest_kwh": min(float(np.min(ev.battery_j)), float(np.min(st["low"]))) / KWH_J,
            "driving_time_s": float(np.sum(ev.verification.time_s)),
            "day_time_s": float(np.sum(ev.verification.time_s) + np.sum(st["standing_s"])),
            "chargers": int(np.count_nonzero(res.grid.route.charger_w())),
            "solve_time_s": self.solve_time_s,
            "max_violation": ev.verification.max_violation,
        }
        if self.charger_w is not None:
            out["charger_kw"] = self.charger_w / 1e3
        if self.min_charger_w is not None:
            out["min_charger_kw"] = self.min_charger_w / 1e3
            out["min_charger_method"] = self.min_charger_method
        out["reference_solve_time_s"] = self.reference_time_s
        if self.one_trip_time_s is not None:
            out["one_trip_solve_time_s"] = self.one_trip_time_s
            out["day_over_one_trip_time"] = self.solve_time_s / self.one_trip_time_s
        if sensitivities:
            out["sensitivities"] = self.sensitivities()
        out["notes"] = list(self.notes) + list(res.notes)
        out["trips"] = rows
        return out

    def sensitivities(self) -> dict:
        """The day's objective (``objective_unit``) per kWh of the battery window's top and
        per kW more at every charger (``per_common_charger_kw``, the power held: each
        charger's own, or their sized common one); none for the smallest common power (the
        day has no interior below it) nor where the SCP did not converge. Each charger's
        alone (``Result.sensitivities``) costs two re-assemblies of the day each."""
        if self._sensitivities is None:
            keys = ("per_battery_energy_max_kwh", "per_common_charger_kw")
            sens = self.result.sensitivities_of(keys)
            self._sensitivities = {} if sens is None else {
                k: v for k, v in sens.as_dict().items() if k in ("objective_unit", "method") + keys}
        return dict(self._sensitivities)


def _check_trips(day: Day, vehicle: Vehicle, ds: float) -> None:
    """Each trip's budgets against the bus's minimum times, in the trip's own words."""
    seen = {}
    for i, trip in enumerate(day.trips):
        if id(trip.route) in seen:
            continue
        seen[id(trip.route)] = i
        try:
            check_schedule(make_grid(trip.route, ds), vehicle)
        except ScheduleError as exc:
            raise ScheduleError(f"day '{day.name}', trip {i + 1} ('{trip.label}'): {exc}", exc.intervals) from None


def _day_error(exc: InfeasibleError, day: Day, joined: JoinedDay, vehicle: Vehicle) -> InfeasibleError:
    """A day the battery cannot carry, in one line naming the trip and where."""
    shortfall = getattr(exc, "floor_shortfall", None)
    if shortfall is None:
        return InfeasibleError(f"day '{day.name}': {exc}")
    position, lacking = shortfall
    i, at = joined.trip_at(position)
    trip = day.trips[i]
    chargers = joined.route.chargers
    said = "no charger" if chargers is None or not vehicle.kind.grid_charged else (
        f"{chargers.n} charger{'s' if chargers.n != 1 else ''} counted")
    out = InfeasibleError(
        f"day '{day.name}': the battery cannot carry the day: even driving for the least energy it reaches its floor "
        f"in trip {i + 1} of {day.n_trips} ('{trip.label}') at {at:.0f} m of that trip and lacks {lacking:.2f} kWh by "
        f"the day's end (start {vehicle.battery_start_j / KWH_J:g} kWh, floor "
        f"{max(vehicle.battery_end_min_j, vehicle.battery_energy_min_j) / KWH_J:g} kWh, {said})")
    out.floor_shortfall = shortfall
    out.trip = i + 1
    return out


def trip_reference(day: Day, joined: JoinedDay, vehicle: Vehicle, ds: float, eps_mps: float,
                   max_iterations: int) -> tuple[Start | None, float | None, float, list[str]]:
    """The day's first reference: each distinct trip's optimum driven alone, one after the
    other on the joined grid (its nodes are the trips' nodes, a terminal shared), with the
    trips' segment forces, so that the day's first solve is already screened (the limit
    rows far from binding there left out, as a coarser level's start does; a row the day's
    optimum violates is put back). Returns (that start or None, the first trip's solve
    time, the time of all, notes); a trip that cannot be driven alone leaves the automatic
    reference to the day."""
    speeds, forces, first_time, total = {}, {}, None, 0.0
    for i, trip in enumerate(day.trips):
        if id(trip.route) in speeds:
            continue
        try:
            alone = solve(trip.route, vehicle, ds, eps_mps=eps_mps, max_iterations=max_iterations)
        except InputError:  # bad data is the caller's, not a trip that cannot be driven
            raise
        except SocpError as exc:
            return None, first_time, total, [f"trip {i + 1} ('{trip.label}') alone could not be solved ({exc}); the "
                                              f"day starts from the automatic reference"]
        total += alone.solve_time_s
        first_time = alone.solve_time_s if first_time is None else first_time
        speeds[id(trip.route)] = alone.speed_mps
        ev = alone.optimum
        forces[id(trip.route)] = [np.zeros(ev.f_m_n.size) if f is None else f for f in (ev.f_m_n, ev.f_g_n, ev.f_b_n)]
    parts = [speeds[id(t.route)] if i == 0 else speeds[id(t.route)][1:] for i, t in enumerate(day.trips)]
    v = np.concatenate(parts)
    grid = make_grid(joined.route, ds)
    if v.size != grid.n_nodes:
        return None, first_time, total, ["the trips' grids do not join node for node; the day starts from the "
                                         "automatic reference"]
    joined_forces = tuple(np.concatenate([forces[id(t.route)][j] for t in day.trips]) for j in range(3))
    return Start(v, joined_forces if joined_forces[0].size == grid.n_segments else None), first_time, total, []


def _solve_joined(day: Day, joined: JoinedDay, vehicle: Vehicle, ds: float, **kwargs) -> Result:
    """The joined route solved; from a given reference (the trips' optima, a neighbouring
    day's) the first solve already uses the final tolerances (``ScpSolver.run``'s
    ``tight_start``), so a reference that is the optimum ends the SCP at once."""
    try:
        start = kwargs.pop("start", None)
        if start is None:
            return solve(joined.route, vehicle, ds, **kwargs)
        solver = ScpSolver(make_grid(joined.route, ds), vehicle, start=start)
        return solver.run(eps_mps=kwargs["eps_mps"], max_iterations=kwargs["max_iterations"], release=True,
                          progress=kwargs.get("progress"), tight_start=True)
    except InfeasibleError as exc:
        if isinstance(exc, ScheduleError):
            raise
        raise _day_error(exc, day, joined, vehicle) from None


def solve_day(day: Day, vehicle: Vehicle | None = None, ds: float | None = None, *, charger_kw: float | None = None,
              min_charger: bool = False, eps_mps: float = DEFAULT_EPS_MPS,
              max_iterations: int = DEFAULT_MAX_ITERATIONS, one_trip: bool = False, reference_trips: bool = True,
              progress=None) -> DayResult:
    """Solve a day as one route.

    ``vehicle``, ``ds``: default the day file's (else the default bus, 10 m).
    ``charger_kw``: every charger of the day at this power instead of its own.
    ``min_charger``: the smallest power every charger of the day can have in common for the
    day to be feasible (``DayResult.min_charger_w``); the day reported is driven at it.
    ``reference_trips``: start the day's SCP from each distinct trip's optimum driven alone
    (:func:`trip_reference`; its time is in the day's ``solve_time_s``); else from the
    automatic reference. ``one_trip``: the first trip's solve time alone beside the day's
    (that reference's, or one more solve).
    Raises InfeasibleError naming the trip where the battery reaches its floor."""
    vehicle = vehicle or day.vehicle or Vehicle()
    ds = float(ds or day.ds_m or DEFAULT_DS_M)
    kwargs = dict(eps_mps=eps_mps, max_iterations=max_iterations, progress=progress)
    _check_trips(day, vehicle, ds)
    notes: list[str] = []
    if not vehicle.kind.grid_charged and day.charger_count():
        notes.append(f"a {vehicle.powertrain} bus takes no grid energy: the day's chargers are not used")
    begin = time.perf_counter()
    start, one_trip_s, reference_s, said = (None, None, 0.0, []) if not reference_trips else trip_reference(
        day, day.joined(), vehicle, ds, eps_mps, max_iterations)
    notes += said
    if start is not None:
        kwargs["start"] = start
    if min_charger:
        out = _min_charger(day, vehicle, ds, notes, kwargs)
    else:
        power = None if charger_kw is None else float(charger_kw) * 1e3
        joined = day.joined(charger_w=power)
        result = _solve_joined(day, joined, vehicle, ds, **kwargs)
        out = DayResult(day=day, joined=joined, result=result, solve_time_s=0.0, charger_w=power, notes=notes)
    out.solve_time_s = time.perf_counter() - begin
    out.reference_time_s = reference_s
    out.one_trip_time_s = one_trip_s
    if one_trip and one_trip_s is None:
        trip = day.trips[0]
        try:
            alone = solve(trip.route, vehicle, ds, eps_mps=eps_mps, max_iterations=max_iterations)
            out.one_trip_time_s = alone.solve_time_s
        except InputError:
            raise
        except SocpError as exc:
            out.notes.append(f"the first trip alone could not be solved for comparison: {exc}")
    return out


def _min_charger(day: Day, vehicle: Vehicle, ds: float, notes: list, kwargs) -> DayResult:
    if not day.charger_count():
        raise InputError(f"day '{day.name}': the smallest charger: the day has no charger (give charger_kw > 0 at a "
                         f"layover or at a stop of a route)", option="min_charger")
    if not vehicle.kind.grid_charged:
        raise InputError(f"day '{day.name}': the smallest charger: a {vehicle.powertrain} bus takes no grid energy",
                         option="min_charger")
    begin = time.perf_counter()
    common = day.joined(common=True)
    power = None
    try:
        sized = _solve_joined(day, common, vehicle, ds, **kwargs)
        if sized.ok:
            power = float(np.asarray(sized.optimum.own["charger_power_w"]).reshape(-1)[0])
        else:
            notes.append(f"the smallest charger's convex solve ended {sized.status}")
    except InfeasibleError as exc:
        if getattr(exc, "floor_shortfall", None) is not None:
            raise InfeasibleError(f"{exc}; no charger power carries it: the battery's charging limit, window or "
                                  f"the charging times decide") from None
        raise
    except InputError:
        raise
    except SocpError as exc:
        notes.append(f"the smallest charger's convex solve failed ({exc})")
    if power is None:
        return _bisection(day, vehicle, ds, notes, kwargs, begin)
    notes.append(f"smallest common charger power {power / 1e3:.3f} kW (one more variable of the convex problem, its "
                 f"exact re-drive's); the day is driven at it: with the power a variable the problem keeps its interior")
    return DayResult(day=day, joined=common, result=sized, solve_time_s=time.perf_counter() - begin,
                     min_charger_w=power, charger_w=power, min_charger_method="convex", notes=notes)


def _bisection(day: Day, vehicle: Vehicle, ds: float, notes: list, kwargs, begin: float) -> DayResult:
    """The fallback: days at fixed powers, bisected to ``BISECTION_TOLERANCE``."""
    def feasible(p_w):
        joined = day.joined(charger_w=p_w)
        try:
            result = _solve_joined(day, joined, vehicle, ds, **kwargs)
        except InputError:
            raise
        except SocpError:
            return None
        return (joined, result) if result.ok else None

    solves = 0
    hi = max(float(np.max(day.joined().route.charger_w())), 50e3)
    best = feasible(hi)
    solves += 1
    while best is None and solves < 8:
        hi *= 2
        best = feasible(hi)
        solves += 1
    if best is None:
        raise InfeasibleError(f"day '{day.name}': the smallest charger: no day verified up to {hi / 1e3:.0f} kW at every "
                              f"charger", option="min_charger")
    lo = 0.0
    while hi - lo > BISECTION_TOLERANCE * hi:
        mid = 0.5 * (lo + hi)
        got = feasible(mid)
        solves += 1
        if got is None:
            lo = mid
        else:
            hi, best = mid, got
    notes.append(f"smallest common charger power by bisection (the fallback): {solves} days solved, within "
                 f"{BISECTION_TOLERANCE:.0%}; the day is driven at it")
    joined, result = best
    return DayResult(day=day, joined=joined, result=result, solve_time_s=time.perf_counter() - begin,
                     min_charger_w=hi, charger_w=hi, min_charger_method="bisection", notes=notes)


__all__ = ["DayResult", "solve_day"]
