"""What a size costs per 100 km: the components' price spread over their service, and the
energy a solve reports, at the prices of the sizing file.

A component's cost per 100 km is ``price x size x (1 + interest_rate x (service_years + 1)
/ 2) / (service_years x annual_km) x 100``: the price paid back in equal parts over the
service, with simple interest on the mean balance. The energy cost per 100 km of a route
is its fuel (diesel litres, hydrogen kg) and grid electricity at their prices, over its
length; the sizing's energy cost is the weighted mean over the routes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from ...model import InputError, Vehicle, unknown_key_error
from .. import powertrains

# size key -> (component, price key, the vehicle file key of its size at scale 1 (None: the
# size is the amount itself), unit)
COMPONENTS = {
    "battery_scale": ("battery", "battery_eur_per_kwh", "battery_energy_max_kwh", "kwh"),
    "generator_scale": ("generator", "generator_eur_per_kw", "egu_power_max_kw", "kw"),
    "charger_kw": ("charger", "charger_eur_per_kw", None, "kw"),  # a day's chargers' common power
}


@dataclass(frozen=True)
class Prices:
    """The ``[cost]`` table: component prices, energy prices and how the purchase is spread."""

    battery_eur_per_kwh: float | None = None  # per kWh of battery_energy_max_kwh x battery_scale
    generator_eur_per_kw: float | None = None  # per kW of egu_power_max_kw x generator_scale
    charger_eur_per_kw: float | None = None  # per kW of a day's chargers' common power (charger_kw)
    fuel_eur_per_l: float | None = None  # diesel (series hybrid, plug-in)
    hydrogen_eur_per_kg: float | None = None  # fuel cell
    electricity_eur_per_kwh: float | None = None  # grid (battery-electric, plug-in)
    service_years: float | None = None
    interest_rate: float = 0.0  # per year, simple interest on the mean balance
    annual_km: float | None = None

    @classmethod
    def from_mapping(cls, data: dict, where: str = "cost") -> "Prices":
        known = [f.name for f in fields(cls)]
        values = {}
        for key, value in data.items():
            if key not in known:
                raise unknown_key_error(key, known, where)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise InputError(f"{where}: {key} must be a number >= 0, got {value!r}")
            values[key] = float(value)
        for key in ("service_years", "annual_km"):
            if values.get(key) == 0:
                raise InputError(f"{where}: {key} must be > 0, got 0")
        return cls(**values)

    def required(self, key: str, why: str, where: str = "cost") -> float:
        value = getattr(self, key)
        if value is None:
            raise InputError(f"{where}: '{key}' is missing ({why})")
        return value

    def spread_per_100km(self, where: str = "cost") -> float:
        """Cost per 100 km of one euro paid for a component."""
        years = self.required("service_years", "the years a component's price is spread over", where)
        km = self.required("annual_km", "the distance a component's price is spread over", where)
        return (1 + self.interest_rate * (years + 1) / 2) / (years * km) * 100


def check_prices(prices: Prices, vehicle: Vehicle, sized: list[str], where: str = "cost") -> None:
    """Every price the sizing needs is given: each sized component's, the energy's of this
    powertrain, and the service it is spread over; a missing one is named."""
    for key in sized:
        component, price_key, _, _ = COMPONENTS[key]
        prices.required(price_key, f"the {component} is sized", where)
    for key, why in energy_prices(vehicle):
        prices.required(key, why, where)
    prices.spread_per_100km(where)


def energy_prices(vehicle: Vehicle) -> list[tuple[str, str]]:
    """The energy price keys a powertrain needs, with why (``powertrains/``)."""
    return powertrains.of(vehicle).costs.energy_prices(vehicle)


def priced_vehicle(vehicle: Vehicle, prices: Prices) -> Vehicle:
    """The vehicle solved at these prices (a powertrain that minimises its own cost, the
    plug-in bus, takes them; the others are themselves)."""
    return powertrains.of(vehicle).costs.priced_vehicle(vehicle, prices)


def eur_per_objective_unit(vehicle: Vehicle, prices: Prices) -> float:
    """EUR per unit of a solve's objective (``sensitivities["objective_unit"]``): MJ of fuel,
    kWh of battery energy (bought from the grid through the charger) or EUR (the plug-in's,
    already at these prices)."""
    return powertrains.of(vehicle).costs.eur_per_objective_unit(vehicle, prices)


def energy_cost_eur(figures: dict, vehicle: Vehicle, prices: Prices) -> float:
    """The energy one solve's figures (``Result.summary``) cost, EUR."""
    return powertrains.of(vehicle).costs.energy_cost_eur(figures, vehicle, prices)


def component_costs(vehicle: Vehicle, prices: Prices, sizes: dict[str, float]) -> dict[str, dict]:
    """Each component with a price (and the vehicle has): its size, purchase price and cost
    per 100 km at ``sizes`` (scales; a component not sized keeps the vehicle's)."""
    base = vehicle.file_keys()
    out = {}
    for key, (component, price_key, size_key, unit) in COMPONENTS.items():
        price = getattr(prices, price_key)
        if price is None or (component == "generator" and not vehicle.has_generator):
            continue
        if size_key is None:  # the amount itself (the charger's kW), only where it is sized
            if key not in sizes:
                continue
            scale, per_scale = sizes[key], 1.0
        else:
            scale, per_scale = sizes.get(key, base[key]), base[size_key]
        amount = per_scale * scale
        out[component] = {"scale": scale, f"size_{unit}": amount, "price_eur": price * amount,
                          "cost_eur_per_100km": price * amount * prices.spread_per_100km(),
                          "per_scale_eur_per_100km": price * per_scale * prices.spread_per_100km()}
    return out


def charger_kwh_per_kw(vehicle: Vehicle, prices: Prices, distance_m: float) -> float:
    """A kW of a day's common charger power in kWh of battery energy: its annualised price
    over the day's distance, at the price of a kWh of battery energy bought from the grid
    through the charger (``model.chargers.ChargerSizing``)."""
    per_day = prices.charger_eur_per_kw * prices.spread_per_100km() * distance_m / 1e5
    return per_day / (prices.electricity_eur_per_kwh / vehicle.charger_efficiency)


__all__ = ["COMPONENTS", "Prices", "charger_kwh_per_kw", "check_prices", "component_costs", "energy_cost_eur",
           "energy_prices", "eur_per_objective_unit", "priced_vehicle"]
