"""What a sweep case is: its route, its vehicle parameters, its identity, and the sweep
file that lists them. Everything here runs in the sweep's own process (checked before any
case starts) except :func:`prepare` and :func:`case_vehicle`, which workers call too."""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ...model import (
    VEHICLE_FILE_KEYS, InputError, Route, Vehicle, bundled_cycles, bundled_lines, check_keys, cycles_to_route,
    did_you_mean, load_route, load_vehicle, make_grid, read_toml, resolve_cycle, unknown_key_error, vehicle_from_mapping,
)

# The columns of a case's row after case_id, route and its parameters: the energy columns
# of every powertrain (a powertrain leaves those it has not empty), a day's, and the energy
# cost at the sweep's prices (``cost``), so that rows of different vehicles compare.
RESULT_COLUMNS = [
    "status", "converged", "verified", "powertrain", "distance_m", "fuel_mj", "fuel_l_per_100km", "hydrogen_kg",
    "battery_energy_used_kwh", "electricity_kwh", "grid_energy_kwh", "battery_energy_lowest_kwh", "energy_kwh_per_km",
    "energy_cost_eur_per_100km", "min_charger_kw", "driving_time_s", "iterations",
    "solve_time_s", "assembly_time_s", "cpu_time_s", "reused", "error",
]
# Grid keys that are not vehicle parameters: a vehicle file (its own parameters: a
# powertrain compared with another, not one base vehicle with its powertrain switched) and
# the common power of a day's chargers (kW).
VEHICLE_FILE = "vehicle"
CHARGER_KW = "charger_kw"
CASE_KEYS = (VEHICLE_FILE, CHARGER_KW)
SWEEP_FILE_KEYS = ("routes", "days", "ds", "vehicle", "grid", "cases", "scheduler", "workers", "eps_mps", "max_iterations",
                   "min_charger", "cost")


@dataclass(frozen=True)
class RouteSpec:
    """What a worker needs to rebuild a route: its label, kind and source."""

    label: str  # as the user wrote it; part of the case key
    kind: str  # "cycle" (bundled name or CSV path), "route" (TOML path) or "object"
    source: object  # absolute path string, bundled cycle name, or a Route
    key: str  # identifies the source for a worker's cache (path, name, or digest of a Route)
    chargers: object = None  # a day's: model.chargers.ChargerSizing when a sizing sizes its chargers


@dataclass(frozen=True)
class Task:
    """One case as it is sent (pickled) to a worker."""

    case_id: str
    route: RouteSpec
    params: tuple[tuple[str, float], ...]  # as given, file keys and units
    ds: float
    vehicle: Vehicle  # base vehicle
    eps_mps: float
    max_iterations: int
    reuse: bool
    prices: object = None  # sizing.costs.Prices: the energy cost of the row, if the sweep has a [cost]
    min_charger: bool = False  # a day's smallest common charger power too
    # finished optima to start from, ((params, speed m/s per node), ...): the sweep's Planner
    # (order.py) sends those of the best start there is, whichever worker found them
    starts: tuple = ()


def case_key(route_label: str, params: Mapping[str, float]) -> str:
    """Stable identity of a case: route label plus its parameters (order and int/float free)."""
    canon = json.dumps({"route": str(route_label), "params": {
        k: params[k] if isinstance(params[k], str) else float(params[k]) for k in sorted(params)}}, sort_keys=True)
    return hashlib.sha1(canon.encode()).hexdigest()[:16]


WORKER_FAILED = "worker failed"  # status of a case whose task failed twice outside the case itself
# a solved case's optimum speed (m/s per node) in the row its worker returns: taken off by the
# backend for the Planner (order.py), never a column
OPTIMUM = "_optimum_speed_mps"


def blank_row(task: Task) -> dict:
    """A case's row before it is solved: its identity and parameters, every result empty."""
    row = {"case_id": task.case_id, "route": task.route.label}
    row.update(dict(task.params))
    row.update({c: None for c in RESULT_COLUMNS})
    row["error"] = ""
    return row


def failed_row(task: Task, message: str) -> dict:
    """The row of a case whose task failed twice outside the case (its worker died, ...)."""
    row = blank_row(task)
    row.update(status=WORKER_FAILED, converged=False, verified=False, error=message)
    return row


def relative(a: float, b: float) -> float:
    return abs(a - b) / max(abs(a), abs(b), 1e-12)


def distance(a: dict, b: dict, weights: dict | None = None) -> float:
    """Between two cases' parameters: the root sum of squared relative differences (each
    times its weight, when given); inf when they set different parameters."""
    if a.keys() != b.keys() or any(isinstance(a[k], str) and a[k] != b[k] for k in a):
        return math.inf  # another vehicle file: its own powertrain, no neighbour
    numbers = [k for k in a if not isinstance(a[k], str)]
    if weights is None:
        return math.sqrt(sum(relative(a[k], b[k]) ** 2 for k in numbers))
    return math.sqrt(sum((weights[k] * relative(a[k], b[k])) ** 2 for k in numbers))


def _check_key(key: str, where: str) -> None:
    if key not in VEHICLE_FILE_KEYS and key not in CASE_KEYS:
        raise unknown_key_error(key, [*VEHICLE_FILE_KEYS, *CASE_KEYS], where)


def _check_value(key: str, value, where: str):
    if key == VEHICLE_FILE:
        if not isinstance(value, (str, Path)):
            raise InputError(f"{where}: vehicle values must be vehicle files' names, got {value!r}")
        return str(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{where}: {key} values must be finite numbers, got {value!r}")
    return float(value)


def expand_cases(params, where: str = "sweep") -> list[dict[str, float]]:
    """A grid (``key -> list``, crossed in key order) or an explicit list of dicts -> list of dicts."""
    if params is None:
        return [{}]
    if isinstance(params, Mapping):
        keys, values = [], []
        for key, vals in params.items():
            _check_key(key, f"{where} grid")
            if isinstance(vals, (str, bytes)) or not isinstance(vals, Iterable):
                vals = [vals]
            vals = [_check_value(key, v, f"{where} grid") for v in vals]
            if not vals:
                raise InputError(f"{where} grid: {key} has no values")
            keys.append(key)
            values.append(vals)
        cases = [dict(zip(keys, combo)) for combo in itertools.product(*values)]
    elif isinstance(params, Sequence) and not isinstance(params, (str, bytes)):
        cases = []
        for i, case in enumerate(params):
            if not isinstance(case, Mapping):
                raise InputError(f"{where}: case {i} must be a mapping of vehicle parameters, got {case!r}")
            for key in case:
                _check_key(key, f"{where} case {i}")
            cases.append({k: _check_value(k, v, f"{where} case {i}") for k, v in case.items()})
        if not cases:
            raise InputError(f"{where}: the list of cases is empty")
    else:
        raise InputError(f"{where}: parameters must be a grid (dict of lists) or a list of dicts, got {type(params).__name__}")
    return cases


def parameter_keys(cases: list[dict[str, float]]) -> list[str]:
    """The parameters the cases set, in the order they first appear."""
    return list(dict.fromkeys(k for c in cases for k in c))


def route_spec(item, base_dir: str | Path | None = None) -> RouteSpec:
    """Classify a route argument: a bundled cycle or line name, a cycle CSV or route TOML
    path (relative paths resolve against ``base_dir``, default: cwd), or a Route."""
    if isinstance(item, RouteSpec):
        return item
    if isinstance(item, Route):
        import pickle

        return RouteSpec(item.name, "object", item, hashlib.sha1(pickle.dumps(item)).hexdigest())
    if not isinstance(item, (str, Path)):
        raise InputError(f"route {item!r}: expected a bundled cycle name, a cycle CSV or route TOML path, or a Route")
    label = str(item)
    if isinstance(item, str) and item in bundled_cycles():
        return RouteSpec(label, "cycle", item, item)
    if isinstance(item, str) and item in bundled_lines():
        path = str(bundled_lines()[item])
        return RouteSpec(label, "route", path, path)
    path = Path(item).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    if not path.exists():
        if path.suffix == "":
            hint = did_you_mean(label, [*bundled_cycles(), *bundled_lines()], "bundled cycles and lines")
            raise InputError(f"route '{label}' is neither a file nor a bundled cycle or line{hint}")
        raise InputError(f"route '{label}': file {path} not found")
    kind = {".toml": "route", ".csv": "cycle"}.get(path.suffix.lower())
    if kind is not None:
        return RouteSpec(label, kind, str(path.resolve()), str(path.resolve()))
    raise InputError(f"route '{label}': expected a .toml route or a .csv cycle file")


def day_spec(item, base_dir: str | Path | None = None) -> RouteSpec:
    """A day file (``model/day.py``) as a route of a sweep or a sizing: its trips joined."""
    if isinstance(item, RouteSpec):
        return item
    if not isinstance(item, (str, Path)):
        raise InputError(f"day {item!r}: expected a day file's path")
    path = Path(item).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    if not path.is_file():
        raise InputError(f"day '{item}': file {path} not found")
    return RouteSpec(str(item), "day", str(path.resolve()), str(path.resolve()))


def route_specs(routes, days=(), base_dir: str | Path | None = None, where: str = "sweep",
                twice: str = "") -> tuple[RouteSpec, ...]:
    """The routes and days of a sweep or a sizing as specs, at least one, none twice."""
    if isinstance(routes, (str, Path, Route, RouteSpec)):
        routes = [routes]
    if isinstance(days, (str, Path)):
        days = [days]
    specs = tuple(route_spec(r, base_dir) for r in routes or ()) + tuple(day_spec(d, base_dir) for d in days or ())
    if not specs:
        raise InputError(f"{where}: no route given")
    labels = [s.label for s in specs]
    dup = next((lab for lab in labels if labels.count(lab) > 1), None)
    if dup is not None:
        raise InputError(f"{where}: route '{dup}' is listed twice" + (f" ({twice})" if twice else ""))
    return specs


def days_vehicle(specs, where: str):
    """The vehicle the days name when no other is given: theirs if they agree, else None
    (the default bus); days that name different vehicles need one given."""
    named = [d.vehicle for d in (load_day_of(s) for s in specs if s.kind == "day") if d.vehicle is not None]
    if not named:
        return None
    if any(v != named[0] for v in named[1:]):
        raise InputError(f"{where}: the days name different vehicles; give the vehicle to use (vehicle = ...)")
    return named[0]


def load_day_of(spec: RouteSpec):
    """The day of a day spec (``model.day.Day``)."""
    from ...model.day import load_day

    return load_day(spec.source)


def day_files(path: str | Path) -> list[Path]:
    """The files a day file names (its trips' route, cycle and stops files, its vehicle file),
    resolved as ``model/day.py`` resolves them, each once: what its rows depend on besides
    the day file itself. A name that is no file (a bundled line or cycle) is left out."""
    path = Path(path)
    base = path.resolve().parent
    data = read_toml(path, "day")
    names = []
    vehicle = data.get("vehicle")
    names.append(vehicle.get("file") if isinstance(vehicle, dict) else vehicle)
    for trip in data.get("trips") or ():
        if isinstance(trip, dict):
            names += [trip.get("route"), trip.get("cycle")]
            options = trip.get("filter")
            names.append(options.get("stops") if isinstance(options, dict) else None)
    files = (Path(n).expanduser() for n in names if isinstance(n, str))
    found = ((f if f.is_absolute() else base / f).resolve() for f in files)
    return list(dict.fromkeys(f for f in found if f.is_file()))


def _load(spec: RouteSpec):
    """(route, reference speed source or None): cycles use their mean speed as reference."""
    if spec.kind == "object":
        return spec.source, None
    if spec.kind == "day":
        return load_day_of(spec).joined(sizing=spec.chargers).route, None
    if spec.kind == "route":
        return load_route(spec.source), None
    cr = cycles_to_route([resolve_cycle(spec.source)])
    return cr.route, cr


def prepare(spec: RouteSpec, ds: float):
    """Grid and (for cycles) the initial reference, as :func:`filter_cycles` does."""
    route, cr = _load(spec)
    grid = make_grid(route, ds)  # a route with signals: each case plans it (apps/signals/cases.py)
    return grid, (None if cr is None else cr.reference_on(grid))


def case_vehicle(base: Vehicle, params: Mapping[str, float]) -> Vehicle:
    """The base vehicle with file-style parameters (engineering units) applied; an invalid
    vehicle is an error naming the case's parameters. The keys that are no vehicle
    parameter (``CASE_KEYS``) are left to the caller (the base is already the case's file)."""
    own = {k: v for k, v in params.items() if k not in CASE_KEYS}
    where = "sweep case " + ", ".join(f"{k} = {v}" if isinstance(v, str) else f"{k} = {v:g}" for k, v in params.items())
    return vehicle_from_mapping(own, where=where, base=base)


def resolve_vehicle_file(name: str, base_dir: str | Path | None) -> Path:
    """A grid's vehicle file name as a path (relative to ``base_dir``), which must exist."""
    path = Path(name).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    if not path.is_file():
        raise InputError(f"sweep grid: vehicle file '{name}' not found ({path})")
    return path


def file_value(vehicle: Vehicle, key: str) -> float | None:
    """The vehicle's value of a file key, in the file's units (None for a case key)."""
    if key in CASE_KEYS:
        return None
    name, factor = VEHICLE_FILE_KEYS[key]
    return getattr(vehicle, name) / factor


def base_vehicle(vehicle) -> Vehicle:
    """The vehicle a sweep's parameters modify: a Vehicle, a mapping of file keys or a TOML path."""
    if vehicle is None:
        return Vehicle()
    if isinstance(vehicle, Vehicle):
        return vehicle
    if isinstance(vehicle, Mapping):
        return vehicle_from_mapping(dict(vehicle), where="sweep vehicle")
    if isinstance(vehicle, (str, Path)):
        return load_vehicle(vehicle)
    raise InputError(f"sweep: vehicle must be a Vehicle, a mapping of file keys or a TOML path, got {vehicle!r}")


def load_sweep_file(path: str | Path) -> dict:
    """Read and check a sweep TOML; returns keyword arguments for :func:`sweep`."""
    from ..files import file_vehicle, routes_and_days

    path = Path(path)
    data = read_toml(path, "sweep")
    check_keys(data, SWEEP_FILE_KEYS, str(path))
    if "grid" in data and "cases" in data:
        raise InputError(f"{path}: give either [grid] or [[cases]], not both")
    params = data.get("grid", data.get("cases"))
    if "grid" in data and not isinstance(params, dict):
        raise InputError(f"{path}: [grid] must be a table of key = [values]")
    if "cases" in data and not isinstance(params, list):
        raise InputError(f"{path}: cases must be an array of tables ([[cases]])")
    out = routes_and_days(data, path)
    out["params"] = params
    if "min_charger" in data and not isinstance(data["min_charger"], bool):
        raise InputError(f"{path}: min_charger must be true or false, got {data['min_charger']!r}")
    if "cost" in data and not isinstance(data["cost"], dict):
        raise InputError(f"{path}: [cost] must be a table of energy prices")
    out.update({k: data[k] for k in ("ds", "workers", "eps_mps", "max_iterations", "min_charger", "cost") if k in data})
    vehicle = file_vehicle(data.get("vehicle"), path)
    if vehicle is not None:
        out["vehicle"] = vehicle
    if "scheduler" in data:
        if not isinstance(data["scheduler"], str):
            raise InputError(f"{path}: scheduler must be an address or \"local-cluster\", got {data['scheduler']!r}")
        out["scheduler"] = data["scheduler"]
    return out


__all__ = ["CASE_KEYS", "CHARGER_KW", "OPTIMUM", "RESULT_COLUMNS", "SWEEP_FILE_KEYS", "VEHICLE_FILE", "WORKER_FAILED", "blank_row",
           "distance", "failed_row", "relative", "resolve_vehicle_file", "RouteSpec", "Task", "base_vehicle", "case_key", "case_vehicle",
           "day_files", "day_spec", "days_vehicle", "expand_cases", "file_value", "load_day_of", "load_sweep_file", "parameter_keys", "prepare",
           "route_spec", "route_specs"]
