"""What a sizing is asked: routes and their weights, the base vehicle, the sizes to choose
within bounds and the prices; the sizing file that says it. Checked whole before any
solve, each error one line naming the key."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..model import InputError, Route, Vehicle, vehicle_from_mapping
from ..model.toml_keys import check_keys, read_toml, unknown_key_error

from ..core.api import DEFAULT_DS_M
from .sizing_costs import COMPONENTS, Prices, check_prices, priced_vehicle
from .sweep.cases import RouteSpec, base_vehicle, prepare, route_spec

SIZE_FILE_KEYS = ("routes", "weights", "ds", "vehicle", "size", "cost")
SIZE_KEYS = tuple(COMPONENTS)  # battery_scale, generator_scale


@dataclass(frozen=True)
class SizingProblem:
    """A checked sizing: minimise the total cost per 100 km over the sizes within bounds."""

    routes: tuple[RouteSpec, ...]
    weights: tuple[float, ...]  # summing to 1
    ds: float  # m
    vehicle: Vehicle  # the base vehicle (a plug-in bus at the prices of ``prices``)
    bounds: dict[str, tuple[float, float]]  # size key -> (lower, upper) scale
    prices: Prices

    @property
    def sized(self) -> list[str]:
        return list(self.bounds)


def _bounds(bounds, vehicle: Vehicle, where: str) -> dict[str, tuple[float, float]]:
    if not isinstance(bounds, Mapping) or not bounds:
        raise InputError(f"{where}: give the sizes to choose as [lower, upper], e.g. battery_scale = [0.5, 4.0] "
                         f"(sizes: {', '.join(SIZE_KEYS)})")
    out = {}
    for key, pair in bounds.items():
        if key not in SIZE_KEYS:
            raise unknown_key_error(key, SIZE_KEYS, where)
        if isinstance(pair, (str, bytes)) or not isinstance(pair, Sequence) or len(pair) != 2 or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in pair):
            raise InputError(f"{where} {key}: expected [lower, upper], two numbers, got {pair!r}")
        lower, upper = float(pair[0]), float(pair[1])
        if lower <= 0:
            raise InputError(f"{where} {key}: the lower bound must be > 0 (a scale), got {pair[0]!r}")
        if lower >= upper:
            raise InputError(f"{where} {key}: the lower bound {pair[0]!r} is not below the upper bound {pair[1]!r}")
        if key == "generator_scale" and not vehicle.has_generator:
            raise InputError(f"{where} {key}: a {vehicle.powertrain} bus has no generator to size")
        out[key] = (lower, upper)
    return out


def _weights(weights, n: int, where: str) -> tuple[float, ...]:
    if weights is None:
        return (1.0 / n,) * n
    if isinstance(weights, (str, bytes)) or not isinstance(weights, Sequence) or len(weights) != n:
        raise InputError(f"{where}: weights must be a list of {n} numbers, one per route, got {weights!r}")
    if not all(isinstance(w, (int, float)) and not isinstance(w, bool) and math.isfinite(w) and w >= 0
               for w in weights) or not sum(weights) > 0:
        raise InputError(f"{where}: weights must be numbers >= 0, not all 0, got {weights!r}")
    total = float(sum(weights))
    return tuple(float(w) / total for w in weights)


def sizing_problem(routes, bounds, cost, *, weights=None, ds: float = DEFAULT_DS_M, vehicle=None,
                   base_dir: str | Path | None = None, where: str = "size") -> SizingProblem:
    """Check a sizing (the arguments of :func:`socp.size`); routes are loaded once here so
    that a bad one fails before any solve."""
    if isinstance(routes, (str, Path, Route, RouteSpec)):
        routes = [routes]
    specs = tuple(route_spec(r, base_dir) for r in routes)
    if not specs:
        raise InputError(f"{where}: no route given")
    labels = [s.label for s in specs]
    dup = next((lab for lab in labels if labels.count(lab) > 1), None)
    if dup is not None:
        raise InputError(f"{where}: route '{dup}' is listed twice (give it a larger weight instead)")
    if not (isinstance(ds, (int, float)) and not isinstance(ds, bool) and ds > 0 and math.isfinite(ds)):
        raise InputError(f"{where}: ds must be a positive number of metres, got {ds!r}")
    base = base_vehicle(vehicle)
    prices = cost if isinstance(cost, Prices) else Prices.from_mapping(dict(cost or {}), f"{where} [cost]")
    sized = _bounds(bounds, base, f"{where} [size]")
    check_prices(prices, base, list(sized), f"{where} [cost]")
    problem = SizingProblem(specs, _weights(weights, len(specs), where), float(ds), priced_vehicle(base, prices),
                            sized, prices)
    for spec in specs:
        prepare(spec, problem.ds)
    return problem


def load_size_file(path: str | Path) -> dict:
    """Read a sizing TOML; returns keyword arguments for :func:`socp.size`."""
    path = Path(path)
    data = read_toml(path, "sizing")
    check_keys(data, SIZE_FILE_KEYS, str(path))
    for key in ("routes", "size", "cost"):
        if key not in data:
            raise InputError(f"{path}: '{key}' is missing" + (" ([size]: the sizes to choose, [lower, upper])"
                                                               if key == "size" else ""))
    routes = [data["routes"]] if isinstance(data["routes"], str) else data["routes"]
    if not isinstance(routes, list) or not routes or not all(isinstance(r, str) for r in routes):
        raise InputError(f"{path}: 'routes' must be a non-empty list of strings, got {data['routes']!r}")
    for key in ("size", "cost"):
        if not isinstance(data[key], dict):
            raise InputError(f"{path}: [{key}] must be a table")
    out = {"routes": routes, "bounds": data["size"], "cost": data["cost"], "base_dir": path.resolve().parent,
           "where": str(path)}
    out.update({k: data[k] for k in ("weights", "ds") if k in data})
    vehicle = data.get("vehicle")
    if isinstance(vehicle, str):
        vpath = Path(vehicle).expanduser()
        out["vehicle"] = vpath if vpath.is_absolute() else path.resolve().parent / vpath
    elif isinstance(vehicle, dict):
        out["vehicle"] = vehicle_from_mapping(vehicle, where=f"{path} [vehicle]")
    elif vehicle is not None:
        raise InputError(f"{path}: vehicle must be a file name or a [vehicle] table, got {vehicle!r}")
    return out


__all__ = ["SIZE_FILE_KEYS", "SIZE_KEYS", "SizingProblem", "load_size_file", "sizing_problem"]
