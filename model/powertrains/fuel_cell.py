"""The fuel-cell bus: the generator is a fuel-cell system burning hydrogen (its power
``fuel_a0 + fuel_a1 P + fuel_a2 P^2`` on the generator keys), a buffer battery,
charge-sustaining; the objective is the hydrogen's energy. Defaults assumed, typical of
12 m fuel-cell buses (examples/vehicles/)."""

from __future__ import annotations

from types import MappingProxyType

from ..units import KWH_J
from .base import HYDROGEN, Powertrain, register


class FuelCell(Powertrain):
    name = "fuel-cell"
    has_generator = True
    charge_sustaining = True
    fuel = HYDROGEN
    generator_name = "fuel-cell system"
    defaults = MappingProxyType({
        "mass_kg": 14500.0, "egu_power_max_w": 85e3, "fuel_a0_w": 2e3, "fuel_a1": 1.8, "fuel_a2_per_w": 3e-6,
        "battery_energy_min_j": 6 * KWH_J, "battery_energy_max_j": 24 * KWH_J, "battery_power_min_w": -100e3,
        "battery_power_max_w": 120e3, "battery_voltage_v": 600.0, "battery_resistance_ohm": 0.15,
    })


FUEL_CELL = register(FuelCell())
