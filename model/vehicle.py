"""The series-HEV vehicle of DESIGN.md Sec. 2, with the default city bus.

Every field carries its unit in its name; SI inside, except that TOML vehicle files use
the units an engineer uses (kWh, kW) as their key names say. Values marked *assumed* in
the field comments are not printed in the paper (its Fig. 2 shows them only as curves).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from pathlib import Path

from ._toml import read_toml, unknown_key_error
from .errors import InputError
from .units import KWH_J


@dataclass(frozen=True)
class Vehicle:
    """A series hybrid: engine-generator unit (EGU), battery, electric machine (EM), brakes."""

    mass_kg: float = 15000.0
    frontal_area_m2: float = 7.54
    drag_coefficient: float = 0.7
    rolling_resistance: float = 0.007
    wheel_radius_m: float = 0.509
    final_gear_ratio: float = 4.7
    wheel_inertia_kgm2: float = 135.22
    em_efficiency: float = 0.85  # charging = discharging, inverter included
    battery_power_min_w: float = -66e3  # charging limit (negative)
    battery_power_max_w: float = 79.2e3
    battery_energy_min_j: float = 0.2 * KWH_J
    battery_energy_max_j: float = 1.2 * KWH_J
    battery_resistance_ohm: float = 0.5
    battery_voltage_v: float = 330.0  # open-circuit voltage
    egu_power_max_w: float = 180e3
    em_torque_min_nm: float = -2000.0  # b1, assumed
    em_torque_max_nm: float = 2000.0  # b3, assumed
    em_power_min_w: float = -200e3  # b2
    em_power_max_w: float = 200e3  # b4
    fuel_a0_w: float = 25e3  # EGU fuel power a0 + a1 P_G + a2 P_G^2, assumed
    fuel_a1: float = 2.18  # assumed
    fuel_a2_per_w: float = 2.0e-6  # assumed
    air_density_kgm3: float = 1.18  # assumed
    gravity_mps2: float = 9.81  # assumed
    fuel_heating_value_j_per_l: float = 35.8e6  # diesel, assumed
    # Service-braking limit (not in the paper, assumed; bus test cycles brake at up to 3.6 m/s^2
    # in single seconds, 2.1 at their 99th percentile): without it the
    # brakes are unbounded and a tight schedule is met by emergency stops. inf removes it.
    decel_max_mps2: float = 3.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"vehicle: {f.name} must be a number, got {value!r}")
            if not math.isfinite(value) and not (f.name == "decel_max_mps2" and value == math.inf):
                raise InputError(f"vehicle: {f.name} must be finite, got {value!r}")
        positive = (
            "mass_kg frontal_area_m2 drag_coefficient wheel_radius_m final_gear_ratio "
            "battery_power_max_w battery_voltage_v egu_power_max_w em_torque_max_nm "
            "em_power_max_w fuel_a1 decel_max_mps2 air_density_kgm3 gravity_mps2 fuel_heating_value_j_per_l"
        ).split()
        for name in positive:
            if getattr(self, name) <= 0:
                raise InputError(f"vehicle: {name} must be > 0, got {getattr(self, name)!r}")
        nonneg = "rolling_resistance wheel_inertia_kgm2 battery_resistance_ohm fuel_a0_w fuel_a2_per_w".split()
        for name in nonneg:
            if getattr(self, name) < 0:
                raise InputError(f"vehicle: {name} must be >= 0, got {getattr(self, name)!r}")
        for name in ("battery_power_min_w", "em_torque_min_nm", "em_power_min_w"):
            if getattr(self, name) > 0:
                raise InputError(f"vehicle: {name} must be <= 0 (a charging/braking limit), got {getattr(self, name)!r}")
        if not 0 < self.em_efficiency <= 1:
            raise InputError(f"vehicle: em_efficiency must be in (0, 1], got {self.em_efficiency!r}")
        if not 0 <= self.battery_energy_min_j < self.battery_energy_max_j:
            raise InputError(
                "vehicle: battery energy window must satisfy 0 <= min < max, got "
                f"min {self.battery_energy_min_j / KWH_J:g} kWh, max {self.battery_energy_max_j / KWH_J:g} kWh"
            )

    # Derived quantities used throughout (SI).
    @property
    def effective_mass_kg(self) -> float:
        """Mass plus the rotational inertia seen at the wheels, I / r^2."""
        return self.mass_kg + self.wheel_inertia_kgm2 / self.wheel_radius_m**2

    @property
    def em_force_max_n(self) -> float:
        """Wheel force of the EM at its torque limit b3."""
        return self.em_torque_max_nm * self.final_gear_ratio / self.wheel_radius_m

    @property
    def em_force_min_n(self) -> float:
        return self.em_torque_min_nm * self.final_gear_ratio / self.wheel_radius_m

    @property
    def battery_power_best_w(self) -> float:
        """Discharge power that delivers the most electric power: min(P_Bmax, V^2 / 2R)."""
        if self.battery_resistance_ohm == 0:
            return self.battery_power_max_w
        return min(self.battery_power_max_w, self.battery_voltage_v**2 / (2 * self.battery_resistance_ohm))

    @property
    def wheel_power_max_w(self) -> float:
        """Largest mechanical power at the wheels: EM limit or what EGU + battery can feed it."""
        pb = self.battery_power_best_w
        electric = self.egu_power_max_w + pb - self.battery_resistance_ohm * pb**2 / self.battery_voltage_v**2
        return min(self.em_power_max_w, self.em_efficiency * electric)

    def replace(self, **changes: float) -> "Vehicle":
        return dataclasses.replace(self, **changes)


# File keys use engineering units; each maps to (field, factor to SI).
_FILE_UNITS = {"_kwh": ("_j", KWH_J), "_kw": ("_w", 1e3)}


def _file_keys() -> dict[str, tuple[str, float]]:
    keys: dict[str, tuple[str, float]] = {}
    for f in fields(Vehicle):
        for file_suffix, (si_suffix, factor) in _FILE_UNITS.items():
            if f.name.endswith(si_suffix):
                keys[f.name[: -len(si_suffix)] + file_suffix] = (f.name, factor)
                break
        else:
            keys[f.name] = (f.name, 1.0)
    return keys


VEHICLE_FILE_KEYS = _file_keys()


def vehicle_from_mapping(data: dict, where: str = "vehicle", base: Vehicle | None = None) -> Vehicle:
    """Build a vehicle from file-style keys (``battery_energy_max_kwh = 1.2``), on ``base``
    (default: the default bus) for the rest. Errors name ``where`` (the file) and the key."""
    keys = VEHICLE_FILE_KEYS
    values = {}
    for key, value in data.items():
        if key not in keys:
            raise unknown_key_error(key, keys, where)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{where}: {key} must be a number, got {value!r}")
        name, factor = keys[key]
        values[name] = float(value) * factor
    try:
        return (base or Vehicle()).replace(**values)
    except InputError as exc:
        raise InputError(f"{where}: {str(exc).removeprefix('vehicle: ')}") from None


def vehicle(**file_keys) -> Vehicle:
    """The Python API in the vehicle file's units: ``socp.vehicle(battery_energy_max_kwh=2.4,
    egu_power_max_kw=150)``; the same keys, validation and "did you mean" as a TOML file."""
    return vehicle_from_mapping(file_keys, where="vehicle")


def load_vehicle(path: str | Path) -> Vehicle:
    """Read a TOML vehicle file: any subset of the keys of ``VEHICLE_FILE_KEYS``."""
    data = read_toml(path, "vehicle")
    data = data.get("vehicle", data) if isinstance(data.get("vehicle"), dict) else data
    return vehicle_from_mapping(data, where=str(path))
