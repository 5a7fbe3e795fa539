"""The plug-in series hybrid: the paper's diesel hybrid with a larger battery charged from
the grid at the terminus (start charge given, end free above a floor). Its objective is
what the trip costs, in fuel-equivalent energy: the fuel plus the grid charge the battery
energy used will need, at the vehicle's prices. Defaults assumed (examples/vehicles/)."""

from __future__ import annotations

from types import MappingProxyType

from ..units import KJ, KWH_J
from .base import DIESEL, Powertrain, register


class PlugInSeries(Powertrain):
    name = "plug-in-series"
    has_generator = True
    charge_sustaining = False
    fuel = DIESEL
    generator_name = "EGU"
    defaults = MappingProxyType({
        "battery_energy_min_j": 4 * KWH_J, "battery_energy_max_j": 16 * KWH_J, "battery_power_min_w": -150e3,
        "battery_power_max_w": 150e3, "battery_voltage_v": 600.0, "battery_resistance_ohm": 0.12,
    })

    def battery_value(self, vehicle) -> float:
        """The fuel energy that costs as much as the grid charge of a kJ of battery energy."""
        eur_per_j_fuel = vehicle.fuel_price_eur_per_l / vehicle.fuel_heating_value_j_per_l
        eur_per_j_grid = vehicle.electricity_price_eur_per_kwh / 3.6e6 / vehicle.charger_efficiency
        return eur_per_j_grid / eur_per_j_fuel

    def objective_unit(self, vehicle) -> tuple[str, float]:
        """Cost in EUR (the objective is fuel-equivalent energy at the fuel's price)."""
        eur_per_kj = KJ * vehicle.fuel_price_eur_per_l / vehicle.fuel_heating_value_j_per_l
        return "EUR", 1.0 / eur_per_kj


PLUG_IN_SERIES = register(PlugInSeries())
