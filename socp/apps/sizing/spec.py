"""What a sizing is asked: routes and their weights, the base vehicle, the sizes to choose
within bounds and the prices; the sizing file that says it. Checked whole before any
solve, each error one line naming the key."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from ...model import InputError, Vehicle, check_keys, read_toml, unknown_key_error
from ...model.chargers import ChargerSizing

from ...core.api import DEFAULT_DS_M
from .costs import COMPONENTS, Prices, charger_kwh_per_kw, check_prices, priced_vehicle
from ..files import file_vehicle, routes_and_days
from ..sweep.cases import RouteSpec, base_vehicle, days_vehicle, load_day_of, prepare, route_specs

SIZE_FILE_KEYS = ("routes", "days", "weights", "ds", "vehicle", "size", "cost")
SIZE_KEYS = tuple(COMPONENTS)  # battery_scale, generator_scale, charger_kw


@dataclass(frozen=True)
class SizingProblem:
    """A checked sizing: minimise the total cost per 100 km over the sizes within bounds."""

    routes: tuple[RouteSpec, ...]
    weights: tuple[float, ...]  # summing to 1
    ds: float  # m
    vehicle: Vehicle  # the base vehicle (a plug-in bus at the prices of ``prices``)
    bounds: dict[str, tuple[float, float]]  # size key -> (lower, upper) scale (charger_kw: kW)
    prices: Prices

    @property
    def sized(self) -> list[str]:
        """The sizes the optimiser moves; ``charger_kw`` is chosen inside each day's solve."""
        return [k for k in self.bounds if k != "charger_kw"]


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
        if key == "charger_kw" and lower == 0 and upper > 0:
            pass  # no charger at all is a size of the charger
        elif lower <= 0:
            raise InputError(f"{where} {key}: the lower bound must be > 0 (a scale), got {pair[0]!r}")
        if lower >= upper:
            raise InputError(f"{where} {key}: the lower bound {pair[0]!r} is not below the upper bound {pair[1]!r}")
        if key == "generator_scale" and not vehicle.has_generator:
            raise InputError(f"{where} {key}: a {vehicle.powertrain} bus has no generator to size")
        if key == "charger_kw" and not vehicle.kind.grid_charged:
            raise InputError(f"{where} {key}: a {vehicle.powertrain} bus takes no grid energy; no charger to size")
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


def sizing_problem(routes=(), bounds=None, cost=None, *, days=(), weights=None, ds: float = DEFAULT_DS_M,
                   vehicle=None, base_dir: str | Path | None = None, where: str = "size") -> SizingProblem:
    """Check a sizing (the arguments of :func:`socp.size`); routes and days are loaded once
    here so that a bad one fails before any solve."""
    specs = route_specs(routes, days, base_dir, where, twice="give it a larger weight instead")
    if not (isinstance(ds, (int, float)) and not isinstance(ds, bool) and ds > 0 and math.isfinite(ds)):
        raise InputError(f"{where}: ds must be a positive number of metres, got {ds!r}")
    base = base_vehicle(vehicle if vehicle is not None else days_vehicle(specs, where))
    prices = cost if isinstance(cost, Prices) else Prices.from_mapping(dict(cost or {}), f"{where} [cost]")
    sized = _bounds(bounds, base, f"{where} [size]")
    check_prices(prices, base, list(sized), f"{where} [cost]")
    priced = priced_vehicle(base, prices)
    if "charger_kw" in sized:
        specs = (_sized_chargers(specs, sized["charger_kw"], priced, prices, ds, where),)
    problem = SizingProblem(specs, _weights(weights, len(specs), where), float(ds), priced, sized, prices)
    for spec in specs:
        prepare(spec, problem.ds)
    return problem


def _sized_chargers(specs, bounds_kw, vehicle: Vehicle, prices: Prices, ds: float, where: str) -> RouteSpec:
    """The one day whose chargers' common power the sizing chooses, with its price."""
    if len(specs) != 1 or specs[0].kind != "day":
        raise InputError(f"{where} [size] charger_kw: sizes the common power of one day's chargers; give one day "
                         f"(days = [\"day.toml\"]) and no other route")
    spec = specs[0]
    day = load_day_of(spec)
    if not day.charger_count():
        raise InputError(f"{where} [size] charger_kw: day '{spec.label}' has no charger (give charger_kw > 0 at a "
                         f"layover or a stop)")
    distance = day.joined().route.length_m
    sizing = ChargerSizing(bounds_kw[0] * 1e3, bounds_kw[1] * 1e3, charger_kwh_per_kw(vehicle, prices, distance))
    return replace(spec, chargers=sizing)


def load_size_file(path: str | Path) -> dict:
    """Read a sizing TOML; returns keyword arguments for :func:`socp.size`."""
    path = Path(path)
    data = read_toml(path, "sizing")
    check_keys(data, SIZE_FILE_KEYS, str(path))
    for key in ("size", "cost"):
        if key not in data:
            raise InputError(f"{path}: '{key}' is missing" + (" ([size]: the sizes to choose, [lower, upper])"
                                                               if key == "size" else ""))
        if not isinstance(data[key], dict):
            raise InputError(f"{path}: [{key}] must be a table")
    out = routes_and_days(data, path)
    out.update({"bounds": data["size"], "cost": data["cost"], "where": str(path)})
    out.update({k: data[k] for k in ("weights", "ds") if k in data})
    vehicle = file_vehicle(data.get("vehicle"), path)
    if vehicle is not None:
        out["vehicle"] = vehicle
    return out


__all__ = ["SIZE_FILE_KEYS", "SIZE_KEYS", "SizingProblem", "load_size_file", "sizing_problem"]
