"""The vehicle: an electric machine drives the wheels; the sources behind it differ.

Every powertrain shares the wheel side (docs/method.md); each is an object of its own in
``model/powertrains/`` (the charge-sustaining series hybrid of the paper, the default, with
a diesel engine-generator unit, EGU; the fuel-cell bus; the plug-in series hybrid; the
battery-electric bus), which holds its defaults and checks: a vehicle stores the name and
asks it. Every field carries its unit in its name; SI inside,
except that TOML vehicle files use the units an engineer uses (kWh, kW) as their key names
say. Values marked *assumed* in the field comments are not printed in the paper (its Fig. 2
shows them only as curves).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from pathlib import Path

from . import powertrains
from .toml_keys import read_toml, unknown_key_error
from .errors import FieldError, InputError
from .units import KWH_J


@dataclass(frozen=True)
class Vehicle:
    """An electric bus: battery, electric machine (EM), brakes and, but for the
    battery-electric bus, a generator (diesel EGU or fuel cell, ``egu_*``/``fuel_*`` keys)."""

    powertrain: str = powertrains.DEFAULT.name  # the name of a registered powertrain (model/powertrains/)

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
    # Auxiliary load (HVAC, compressors, doors), drawn while driving and during every dwell,
    # when only the battery supplies it (the generator is off at standstill).
    auxiliary_power_w: float = 0.0
    # Start and end charge of the powertrains that are not charge-sustaining (battery-electric,
    # plug-in): None means the window's top (start) and bottom (end floor).
    battery_energy_start_j: float | None = None
    battery_energy_end_min_j: float | None = None
    hydrogen_heating_value_j_per_kg: float = 120e6  # lower heating value (fuel cell)
    fuel_price_eur_per_l: float = 1.6  # plug-in: diesel price, assumed
    electricity_price_eur_per_kwh: float = 0.25  # plug-in: grid price, assumed
    charger_efficiency: float = 0.92  # plug-in: grid to battery, assumed
    # Connection time at a charger of the route (a pantograph's lowering, a plug's handshake):
    # a charger charges for the dwell or layover less this (model/chargers.py)
    charge_delay_s: float = 0.0
    # Component sizes relative to the values above (sizing): ``battery_scale`` x scales the
    # energy window, start and end charge and power limits by x and the resistance by 1/x
    # (x packs in parallel); ``generator_scale`` y scales the generator's power limit and
    # fuel idle term by y and its quadratic term by 1/y; each adds its mass.
    battery_scale: float = 1.0
    generator_scale: float = 1.0
    battery_mass_kg_per_kwh: float = 8.0  # assumed: Li-ion pack, about 125 Wh/kg
    generator_mass_kg_per_kw: float = 4.0  # assumed: diesel genset or fuel-cell system

    @property
    def battery_start_j(self) -> float:
        """Charge at the start (not charge-sustaining powertrains): given, or the window's top."""
        v = self.battery_energy_start_j
        return self.battery_energy_max_j if v is None else v

    @property
    def battery_end_min_j(self) -> float:
        """Lowest charge allowed at the end: given, or the window's bottom."""
        v = self.battery_energy_end_min_j
        return self.battery_energy_min_j if v is None else v

    @property
    def kind(self) -> powertrains.Powertrain:
        """The powertrain object (``model/powertrains/``) this vehicle's name stands for."""
        return powertrains.of(self.powertrain)

    @property
    def has_generator(self) -> bool:
        return self.kind.has_generator

    @property
    def charge_sustaining(self) -> bool:
        """End charge equal to the start charge; else start given and the end free above a floor."""
        return self.kind.charge_sustaining

    @property
    def fuel(self) -> str:
        """What the generator burns ("diesel", "hydrogen"), "" without one."""
        fuel = self.kind.fuel
        return "" if fuel is None else fuel.name

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "powertrain":
                if not isinstance(value, str):
                    raise InputError(f"vehicle: powertrain must be a string, got {value!r}")
                continue
            if f.name in ("battery_energy_start_j", "battery_energy_end_min_j") and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"vehicle: {f.name} must be a number, got {value!r}")
            if not math.isfinite(value) and not (f.name == "decel_max_mps2" and value == math.inf):
                raise InputError(f"vehicle: {f.name} must be finite, got {value!r}")
        positive = (
            "mass_kg frontal_area_m2 drag_coefficient wheel_radius_m final_gear_ratio "
            "battery_power_max_w battery_voltage_v em_torque_max_nm hydrogen_heating_value_j_per_kg "
            "em_power_max_w decel_max_mps2 air_density_kgm3 gravity_mps2 fuel_heating_value_j_per_l"
        ).split() + list(self.kind.positive_fields())
        for name in positive:
            if getattr(self, name) <= 0:
                raise FieldError(name, getattr(self, name), "must be > 0")
        nonneg = ("rolling_resistance wheel_inertia_kgm2 battery_resistance_ohm fuel_a0_w fuel_a2_per_w "
                  "auxiliary_power_w fuel_price_eur_per_l electricity_price_eur_per_kwh battery_mass_kg_per_kwh "
                  "generator_mass_kg_per_kw charge_delay_s").split()
        for name in ("battery_scale", "generator_scale"):
            if not getattr(self, name) > 0:
                raise InputError(f"vehicle: {name} must be > 0, got {getattr(self, name)!r}")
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
        if not 0 < self.charger_efficiency <= 1:
            raise InputError(f"vehicle: charger_efficiency must be in (0, 1], got {self.charger_efficiency!r}")
        if self.auxiliary_power_w > self.battery_power_best_w * (1 - 1e-9):
            raise InputError(f"vehicle: auxiliary_power {self.auxiliary_power_w / 1e3:g} kW is more than the battery "
                             f"can supply at a stop ({self.battery_power_best_w / 1e3:g} kW)")
        self.kind.check(self)

    @property
    def dwell_battery_power_w(self) -> float:
        """Chemical battery power that supplies the auxiliary load at standstill, with the
        battery's loss: the smaller root of P - R P^2 / V^2 = P_aux."""
        p_aux, r, v2 = self.auxiliary_power_w, self.battery_resistance_ohm, self.battery_voltage_v**2
        if p_aux == 0 or r == 0:
            return p_aux
        return 2 * p_aux / (1 + math.sqrt(1 - 4 * r * p_aux / v2))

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
        electric = (self.kind.supply_max_w(self) + pb - self.battery_resistance_ohm * pb**2 / self.battery_voltage_v**2
                    - self.auxiliary_power_w)  # the auxiliary load is served first
        return min(self.em_power_max_w, self.em_efficiency * electric)

    def replace(self, **changes) -> "Vehicle":
        """Another vehicle with ``changes`` (SI fields); a new ``battery_scale`` or
        ``generator_scale`` resizes the component (see :meth:`resized`)."""
        sizes = {k: changes.pop(k) for k in ("battery_scale", "generator_scale") if k in changes}
        out = dataclasses.replace(self, **changes) if changes else self
        return out.resized(**sizes) if sizes else out

    def file_keys(self) -> dict:
        """Every parameter in the vehicle file's keys and units, at scale 1 with the scales
        given apart, so that ``vehicle_from_mapping(v.file_keys())`` rebuilds ``v``."""
        base = self.resized(1.0, 1.0)
        out = {}
        for key, (name, factor) in VEHICLE_FILE_KEYS.items():
            value = getattr(base, name)
            if value is not None:  # a start or end charge left at its default stays out
                out[key] = value if factor is None else value / factor
        out["battery_scale"], out["generator_scale"] = self.battery_scale, self.generator_scale
        return out

    def resized(self, battery_scale: float | None = None, generator_scale: float | None = None) -> "Vehicle":
        """The vehicle with its battery and generator at new sizes (relative to the values at
        scale 1): every size-dependent value is rescaled from the current scale, and the
        mass changes by the component mass added or removed."""
        x0, y0 = self.battery_scale, self.generator_scale
        x = x0 if battery_scale is None else float(battery_scale)
        y = y0 if generator_scale is None else float(generator_scale)
        for name, value in (("battery_scale", x), ("generator_scale", y)):
            if not value > 0:
                raise InputError(f"vehicle: {name} must be > 0, got {value!r}")
        bx, gy = x / x0, y / y0
        base_kwh = self.battery_energy_max_j / KWH_J / x0  # the pack's top at scale 1
        base_kw = self.egu_power_max_w / 1e3 / y0
        opt = lambda v, f: None if v is None else v * f  # noqa: E731 - optional charges
        return dataclasses.replace(
            self, battery_scale=x, generator_scale=y,
            battery_energy_min_j=self.battery_energy_min_j * bx, battery_energy_max_j=self.battery_energy_max_j * bx,
            battery_energy_start_j=opt(self.battery_energy_start_j, bx),
            battery_energy_end_min_j=opt(self.battery_energy_end_min_j, bx),
            battery_power_min_w=self.battery_power_min_w * bx, battery_power_max_w=self.battery_power_max_w * bx,
            battery_resistance_ohm=self.battery_resistance_ohm / bx,
            egu_power_max_w=self.egu_power_max_w * gy, fuel_a0_w=self.fuel_a0_w * gy, fuel_a2_per_w=self.fuel_a2_per_w / gy,
            mass_kg=self.mass_kg + (x - x0) * base_kwh * self.battery_mass_kg_per_kwh
            + (y - y0) * base_kw * self.generator_mass_kg_per_kw,
        )


# File keys use engineering units; each maps to (field, factor to SI).
_FILE_UNITS = {"_kwh": ("_j", KWH_J), "_kw": ("_w", 1e3)}


def _file_keys() -> dict[str, tuple[str, float | None]]:
    keys: dict[str, tuple[str, float | None]] = {"powertrain": ("powertrain", None)}
    for f in fields(Vehicle):
        if f.name == "powertrain":
            continue
        for file_suffix, (si_suffix, factor) in _FILE_UNITS.items():
            # a power (``_w``) becomes ``_kw``, but not a coefficient per watt (``_per_w``), which
            # keeps its unit: 1/kW would need the inverse factor
            if f.name.endswith(si_suffix) and not f.name.endswith("_per" + si_suffix):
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
        name, factor = keys[key]
        if factor is None:  # the powertrain
            if value not in powertrains.names():
                raise InputError(f"{where}: powertrain must be one of {', '.join(powertrains.names())}, got {value!r}")
            values[name] = value
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{where}: {key} must be a number, got {value!r}")
        values[name] = float(value) * factor
    if base is None:  # the powertrain's defaults, then the file's values
        base = Vehicle(**powertrains.of(values.get("powertrain", powertrains.DEFAULT.name)).vehicle_defaults())
    elif "powertrain" in values and values["powertrain"] != base.powertrain:
        # another powertrain on a given base: its generator and charge keys must change too
        values = {**powertrains.of(values["powertrain"]).vehicle_defaults(), **values}
    try:
        return base.replace(**values)
    except FieldError as exc:  # say it in the file's key and unit, with what to do there
        key, factor = next(((k, f) for k, (n, f) in keys.items() if n == exc.field), (exc.field, None))
        numeric = isinstance(exc.value, (int, float)) and factor
        given = repr(float(data[key]) if key in data else exc.value / factor) if numeric else repr(exc.value)
        raise InputError(f"{where}: {exc.phrase(key, given, exc.fix.format(key=key))}") from None
    except InputError as exc:
        message = str(exc).removeprefix("vehicle: ")
        for key, (name, _) in keys.items():  # say it in the file's keys
            message = message.replace(name, key) if key != name else message
        raise InputError(f"{where}: {message}") from None


def vehicle(**file_keys) -> Vehicle:
    """The Python API in the vehicle file's units: ``socp.vehicle(battery_energy_max_kwh=2.4,
    egu_power_max_kw=150)``; the same keys, validation and "did you mean" as a TOML file."""
    return vehicle_from_mapping(file_keys, where="vehicle")


def load_vehicle(path: str | Path) -> Vehicle:
    """Read a TOML vehicle file: any subset of the keys of ``VEHICLE_FILE_KEYS``."""
    from .toml_keys import vehicle_keys

    data = vehicle_keys(read_toml(path, "vehicle"), VEHICLE_FILE_KEYS, str(path))
    return vehicle_from_mapping(data, where=str(path))
