"""What every powertrain object is, and the registry each layer keeps its parts in.

A powertrain is one object with one home per layer (docs/powertrains.md). This module
defines the parameter-level object (:class:`Powertrain`: name, capabilities, defaults,
checks, what its objective counts) and :class:`Registry`, the one kind of table each layer
registers its part of a powertrain in, under the powertrain's name. Generic code looks a
part up by the name a vehicle stores and asks it; it never compares names.
"""

from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass
from types import MappingProxyType
from typing import Generic, Iterable, Mapping, Protocol, TypeVar

from ..errors import FieldError, InputError
from ..units import KJ, KWH_J


class VehicleFields(Protocol):
    """What a powertrain reads of a vehicle (model/vehicle.py's ``Vehicle``), besides the
    fields it names by string: a protocol, because the vehicle imports this module."""

    powertrain: str
    egu_power_max_w: float
    battery_energy_min_j: float
    battery_energy_max_j: float

    @property
    def battery_start_j(self) -> float: ...

    @property
    def battery_end_min_j(self) -> float: ...

# The vehicle fields of a generator (diesel engine-generator unit or fuel-cell system).
GENERATOR_FIELDS = ("egu_power_max_w", "fuel_a0_w", "fuel_a1", "fuel_a2_per_w")
# The start and end charge of a powertrain that is not charge-sustaining.
CHARGE_FIELDS = ("battery_energy_start_j", "battery_energy_end_min_j")


@dataclass(frozen=True)
class Fuel:
    """What a generator burns, and the unit its amount is counted in."""

    name: str  # "diesel", "hydrogen"
    unit: str  # "l", "kg"
    heating_value_field: str  # the vehicle field holding its lower heating value, J per unit

    def amount(self, vehicle: VehicleFields, energy_j: float) -> float:
        """The amount (in ``unit``) that holds ``energy_j`` of fuel energy."""
        return energy_j / getattr(vehicle, self.heating_value_field)


DIESEL = Fuel("diesel", "l", "fuel_heating_value_j_per_l")
HYDROGEN = Fuel("hydrogen", "kg", "hydrogen_heating_value_j_per_kg")


class Powertrain:
    """One powertrain at the parameter level. A subclass sets the class attributes and
    overrides what differs; one instance of it is registered (``register``).

    The sources behind the electric bus: a battery always, a generator when
    ``has_generator`` (its fields ``GENERATOR_FIELDS``), and whatever a powertrain adds of
    its own in the layers above. ``charge_sustaining``: the end charge equals the start;
    else the start charge is given and the end stays above a floor."""

    name: str = ""
    has_generator: bool = False
    charge_sustaining: bool = False
    fuel: Fuel | None = None  # what the generator burns (None: no generator)
    generator_name: str = ""  # how messages name the generator ("EGU", "fuel-cell system"; "" without one)
    # vehicle fields (SI) that differ from the ``Vehicle`` dataclass's (the paper's hybrid)
    defaults: Mapping[str, float] = MappingProxyType({})

    @property
    def grid_charged(self) -> bool:
        """Whether its battery energy is bought from the grid (a start charge is given)."""
        return not self.charge_sustaining

    def vehicle_defaults(self) -> dict:
        """The ``Vehicle`` fields of this powertrain's default bus."""
        return {"powertrain": self.name, **self.defaults}

    def positive_fields(self) -> tuple[str, ...]:
        """Vehicle fields that must be > 0 on this powertrain (besides the shared ones)."""
        return ("egu_power_max_w", "fuel_a1") if self.has_generator else ()

    def supply_max_w(self, vehicle: VehicleFields) -> float:
        """Largest electric power the sources other than the battery give (the generator's
        limit; 0 without one)."""
        return vehicle.egu_power_max_w

    @property
    def sources_name(self) -> str:
        """How messages name what feeds the electric bus: "battery", "EGU + battery", ..."""
        return f"{self.generator_name or 'generator'} + battery" if self.has_generator else "battery"

    def check(self, vehicle: VehicleFields) -> None:
        """Raise ``InputError`` (a ``FieldError`` naming the field) where the vehicle's
        values do not fit this powertrain."""
        if not self.has_generator:
            given = [n for n in GENERATOR_FIELDS if getattr(vehicle, n) != 0]
            if given:
                raise FieldError(given[0], getattr(vehicle, given[0]), "must be 0",
                                 context=f"a {self.name} bus has no generator",
                                 api_hint=f"socp.vehicle(powertrain={self.name!r}) gives that powertrain's defaults",
                                 fix="drop the key {key} (or choose a powertrain with a generator)")
        if self.charge_sustaining:
            for name in CHARGE_FIELDS:
                if getattr(vehicle, name) is not None:
                    others = ", ".join(p.name for p in POWERTRAINS.parts() if not p.charge_sustaining)
                    raise FieldError(name, getattr(vehicle, name), "must not be set",
                                     context=f"a {self.name} bus is charge-sustaining (end charge = start charge)",
                                     fix=f"drop the key {{key}} (it is for the {others} buses)")
            return
        lo, hi = vehicle.battery_energy_min_j, vehicle.battery_energy_max_j
        for name, value in (("battery_energy_start_j", vehicle.battery_start_j),
                            ("battery_energy_end_min_j", vehicle.battery_end_min_j)):
            if not lo <= value <= hi:
                raise InputError(f"vehicle: {name} {value / KWH_J:g} kWh is outside the battery window "
                                 f"{lo / KWH_J:g}-{hi / KWH_J:g} kWh")

    def battery_value(self, vehicle: VehicleFields) -> float:
        """What a kJ of battery energy used is worth in the objective's kJ: nothing where
        the end charge equals the start, else the battery energy itself."""
        return 0.0 if self.charge_sustaining else 1.0

    def objective_unit(self, vehicle: VehicleFields) -> tuple[str, float]:
        """The headline unit of the objective and its size in the objective's kJ: fuel
        energy in MJ with a generator, battery energy in kWh without."""
        return ("MJ", 1e3) if self.has_generator else ("kWh", KWH_J / KJ)


Part = TypeVar("Part")


class Registry(Generic[Part]):
    """One layer's parts of the powertrains, each under its powertrain's name."""

    def __init__(self, what: str, where: str):
        self.what, self.where = what, where  # e.g. "assembly block", "socp.assemble.powertrains"
        self._parts: dict[str, Part] = {}

    def register(self, powertrain: Powertrain, part: Part) -> Part:
        """Register ``part`` for ``powertrain`` (replacing an earlier one); returns it."""
        if not isinstance(powertrain, Powertrain) or not powertrain.name:
            raise InputError(f"{self.where}.register: the first argument must be a named Powertrain, got {powertrain!r}")
        self._parts[powertrain.name] = part
        return part

    def unregister(self, powertrain: Powertrain) -> None:
        """Take ``powertrain``'s part out (a test's powertrain, once the test is done)."""
        self._parts.pop(powertrain.name, None)

    def of(self, vehicle_or_name) -> Part:
        """The part of a vehicle's powertrain (or of a powertrain's name)."""
        name = getattr(vehicle_or_name, "powertrain", vehicle_or_name)
        name = getattr(name, "name", name)
        try:
            return self._parts[name]
        except (KeyError, TypeError):
            raise InputError(f"powertrain {name!r} has no {self.what} ({self.where}.register adds one; "
                             f"registered: {', '.join(self._parts)})") from None

    def get(self, vehicle_or_name, default=None):
        name = getattr(vehicle_or_name, "powertrain", vehicle_or_name)
        return self._parts.get(getattr(name, "name", name), default)

    def names(self) -> tuple[str, ...]:
        return tuple(self._parts)

    def parts(self) -> Iterable[Part]:
        return tuple(self._parts.values())

    def __contains__(self, name) -> bool:
        return name in self._parts


def import_modules(package: str, path) -> None:
    """Import every module of a ``powertrains`` folder (each registers its part); modules
    whose name starts with ``_`` are shared pieces, imported by those that use them."""
    for info in pkgutil.iter_modules(path):
        if not info.name.startswith("_"):
            importlib.import_module(f"{package}.{info.name}")


POWERTRAINS: Registry[Powertrain] = Registry("definition", "socp.model.powertrains")


def register(powertrain: Powertrain) -> Powertrain:
    """Register a powertrain object under its name (the other layers register their parts
    of it in their own registries); returns it."""
    return POWERTRAINS.register(powertrain, powertrain)
