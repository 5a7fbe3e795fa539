"""Each powertrain's part of the applications, registered under its name: its cost terms
for sizing (which energy prices it needs, what a unit of its objective costs, the energy
cost of a solve's figures) and its dynamic-programming stage (``socp validate-dp``), if
the DP models it. ``sizing/costs.py`` and ``dp.py`` ask the :class:`Apps` of a vehicle; a
module of this folder registers one per powertrain (docs/powertrains.md)."""

from __future__ import annotations

from ...model.powertrains import Powertrain, Registry, import_modules


class Costs:
    """What a powertrain's energy costs, at the prices of a sizing file (``sizing.costs.Prices``).

    The default: the battery energy used is bought from the grid through the charger
    (where the powertrain is grid-charged), and nothing else is bought."""

    def __init__(self, powertrain: Powertrain):
        self.powertrain = powertrain

    def energy_prices(self, vehicle) -> list[tuple[str, str]]:
        """The price keys it needs, each with why."""
        if self.powertrain.grid_charged:
            return [("electricity_eur_per_kwh", f"a {self.powertrain.name} bus charges from the grid")]
        return []

    def priced_vehicle(self, vehicle, prices):
        """The vehicle its objective is solved with at these prices (default: itself)."""
        return vehicle

    def eur_per_objective_unit(self, vehicle, prices) -> float:
        """EUR per unit of a solve's objective (``sensitivities["objective_unit"]``)."""
        return prices.electricity_eur_per_kwh / vehicle.charger_efficiency

    def energy_cost_eur(self, figures: dict, vehicle, prices) -> float:
        """The energy one solve's figures (``Result.summary``) cost, EUR."""
        return figures["battery_energy_used_kwh"] * self.eur_per_objective_unit(vehicle, prices)


class FuelCosts(Costs):
    """A powertrain whose objective is the fuel its generator burns (MJ), bought per unit
    of the fuel at the price ``price_key`` (and, grid-charged, its electricity too)."""

    def __init__(self, powertrain: Powertrain, price_key: str):
        super().__init__(powertrain)
        self.price_key = price_key

    def energy_prices(self, vehicle) -> list[tuple[str, str]]:
        own = [(self.price_key, f"a {self.powertrain.name} bus burns {self.powertrain.fuel.name}")]
        return own + super().energy_prices(vehicle)

    def eur_per_objective_unit(self, vehicle, prices) -> float:
        return 1e6 / getattr(vehicle, self.powertrain.fuel.heating_value_field) * getattr(prices, self.price_key)

    def energy_cost_eur(self, figures: dict, vehicle, prices) -> float:
        return figures["fuel_mj"] * self.eur_per_objective_unit(vehicle, prices)


class Apps:
    """A powertrain's part of the applications: its sizing costs and its DP stage (None:
    ``validate-dp`` does not model it)."""

    def __init__(self, powertrain: Powertrain, costs: Costs, dp_stage=None):
        self.powertrain, self.costs, self.dp_stage = powertrain, costs, dp_stage


APPS: Registry[Apps] = Registry("application part (sizing costs, DP stage)", "socp.apps.powertrains")
of = APPS.of
register = APPS.register

import_modules(__name__, __path__)

__all__ = ["APPS", "Apps", "Costs", "FuelCosts", "of", "register"]
