"""Chargers at the stops of a route (docs/method.md, section 10).

A charger stands at a stop and has a grid-side power ``P_c``. While the bus stands there for
a time of fixed length (the stop's dwell; at a terminal between two trips of a day, the
layover), it charges for that time less the connection time ``charge_delay_s`` (a vehicle
key): at most ``P_c t_c`` of grid energy, ``charger_efficiency`` of it at the battery
terminals. Never during a wait of variable length (a timetable's): energy = power x time
would then be bilinear.

A route holds its chargers by stop position, so that a stop inserted by the solver (a halt
at a red signal, which stands at no stop of the line) leaves them where they are. With
``common`` (``socp day --min-charger``) every charger has one grid power in common, a
variable of the problem to be made as small as the route allows; ``power_w`` is then only
where a charger is. With a :class:`ChargerSizing` as well (``socp size``'s ``charger_kw``) that
power is sized instead: within bounds, each kW of it priced in the objective like energy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError


@dataclass(frozen=True)
class ChargerSizing:
    """The common power as a size: within ``[lower_w, upper_w]``, each kW of it costing as much
    as ``battery_kwh_per_kw`` kWh of battery energy (its annualised price over the route, in the
    energy the objective values)."""

    lower_w: float
    upper_w: float
    battery_kwh_per_kw: float

    def __post_init__(self) -> None:
        for name in ("lower_w", "upper_w", "battery_kwh_per_kw"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
                raise InputError(f"charger sizing: {name} must be a finite number >= 0, got {value!r}")
        if self.lower_w > self.upper_w:
            raise InputError(f"charger sizing: lower bound {self.lower_w / 1e3:g} kW above the upper "
                             f"{self.upper_w / 1e3:g} kW")


@dataclass(frozen=True, eq=False)
class Chargers:
    """Chargers by stop position (m, on the route's axis) with their grid-side power (W)."""

    position_m: np.ndarray
    power_w: np.ndarray
    common: bool = False  # one power in common, to be minimised (``power_w`` then only marks where)
    sizing: ChargerSizing | None = None  # with common: the power sized at a price instead of minimised

    def __post_init__(self) -> None:
        pos = np.asarray(self.position_m, dtype=float).reshape(-1)
        power = np.asarray(self.power_w, dtype=float).reshape(-1)
        if pos.size != power.size:
            raise InputError(f"chargers: {pos.size} positions need {pos.size} powers, got {power.size}")
        if np.any(~np.isfinite(power)) or np.any(power < 0):
            i = int(np.flatnonzero(~np.isfinite(power) | (power < 0))[0])
            raise InputError(f"charger at {pos[i]:g} m: charger_kw must be a finite number >= 0, got {power[i] / 1e3:g}")
        if self.sizing is not None and not self.common:
            raise InputError("chargers: a sized charger power is a common one (common = True)")
        keep = power > 0  # a charger of 0 kW is none
        object.__setattr__(self, "position_m", pos[keep])
        object.__setattr__(self, "power_w", power[keep])

    @property
    def n(self) -> int:
        return int(self.position_m.size)

    def at_stops(self, stop_positions_m: np.ndarray) -> np.ndarray:
        """Grid-side power (W) of the charger at each stop (0: none)."""
        stops = np.asarray(stop_positions_m, dtype=float)
        out = np.zeros(stops.size)
        if self.n:
            at = np.abs(stops[:, None] - self.position_m[None, :]) <= 1e-6
            out = at.astype(float) @ self.power_w
        return out

    def check_on(self, stop_positions_m: np.ndarray, where: str) -> None:
        """Every charger must stand at a stop of the route."""
        stops = np.asarray(stop_positions_m, dtype=float)
        for p in self.position_m:
            if not np.any(np.abs(stops - p) <= 1e-6):
                raise InputError(f"{where}: a charger at {p:g} m stands at no stop of the route")

    def with_power(self, power_w: float | None = None, common: bool | None = None,
                   sizing: ChargerSizing | None = None) -> "Chargers":
        """The same chargers, each of ``power_w`` (default: as they are), ``common`` or not,
        their common power sized by ``sizing``."""
        power = self.power_w if power_w is None else np.full(self.n, float(power_w))
        common = self.common if common is None else bool(common)
        return Chargers(self.position_m, power, common or sizing is not None, sizing)


def charging_time_s(dwell_s: np.ndarray, charger_w: np.ndarray, delay_s: float) -> np.ndarray:
    """How long the bus charges at each stop: its dwell (fixed standing) less the connection
    time where a charger is, 0 elsewhere and where the dwell is shorter than the connection."""
    return np.where(np.asarray(charger_w) > 0, np.maximum(np.asarray(dwell_s, float) - float(delay_s), 0.0), 0.0)


__all__ = ["ChargerSizing", "Chargers", "charging_time_s"]
