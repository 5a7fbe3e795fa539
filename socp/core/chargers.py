"""The exact side of a route's chargers (``assemble/chargers.py``): their checks, what they
give the battery at each stop, and their figures.

Written again from the physics, on purpose apart from the assembly and ``model/stops.py``:
the charging time is the dwell (or layover) less the connection time; of the grid energy
``G`` drawn, ``eta G`` reaches the battery terminals, feeds the auxiliary load for the
charging time and charges the battery, whose internal loss at the chemical power ``p = V I``
is ``R (p / V)^2``. For a constant power over the charging time ``t`` the chemical gain
``Q`` is the larger root of ``eta G - P_aux t = Q + R Q^2 / (V^2 t)``: that, not the
assembly's own value, is what the verification adds to the battery at the stop.
"""

from __future__ import annotations

import numpy as np

from ..model import Grid, Vehicle
from ..model import InputError
from ..model.units import KWH_J
from . import powertrains


def charger_stops(route, vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(stop indices, grid-side power W, charging time s) of the chargers the battery takes
    energy from: a charger at the stop, a battery bought from the grid, a dwell longer than
    the connection."""
    if route.chargers is None or not vehicle.kind.grid_charged:
        empty = np.zeros(0)
        return np.zeros(0, dtype=np.int64), empty, empty
    power = route.chargers.at_stops(route.stop_positions_m)
    t_c = np.maximum(route.dwell_s - vehicle.charge_delay_s, 0.0)
    stops = np.flatnonzero((power > 0) & (t_c > 0))
    return stops, power[stops], t_c[stops]


def battery_gain_j(vehicle: Vehicle, grid_j: np.ndarray, t_c: np.ndarray) -> np.ndarray:
    """The chemical energy the battery gains (J) from ``grid_j`` drawn over ``t_c`` seconds,
    the auxiliary load fed first (negative: the charge did not cover it); NaN where the
    battery could not even supply the auxiliary load's remainder."""
    terminal = vehicle.charger_efficiency * np.asarray(grid_j, float) - vehicle.auxiliary_power_w * t_c
    r = vehicle.battery_resistance_ohm / (vehicle.battery_voltage_v**2 * t_c)
    disc = 1.0 + 4.0 * r * terminal
    with np.errstate(invalid="ignore"):
        return np.where(disc >= 0, 2.0 * terminal / (1.0 + np.sqrt(np.maximum(disc, 0.0))), np.nan)


class ChargersExact(powertrains.Source):
    """The route's chargers in the verification and the figures."""

    def __init__(self, grid: Grid, vehicle: Vehicle):
        self.stops, self.power_w, self.charging_s = charger_stops(grid.route, vehicle)
        self.common = bool(grid.route.chargers.common)

    def powers_w(self, own: dict) -> np.ndarray:
        """Each charger's power: the route's, or the common power the solve found."""
        if self.common:
            return np.full(self.stops.size, float(np.asarray(own["charger_power_w"]).reshape(-1)[0]))
        return self.power_w

    def checks(self, c, f_g, own) -> None:
        g = np.asarray(own["charger_grid_energy_j"], float)
        if g.size != self.stops.size:
            raise InputError(f"{g.size} charger energies for {self.stops.size} chargers")
        veh = c.vehicle
        where = c.grid.positions_m[c.grid.stop_nodes[self.stops]]
        limit = self.powers_w(own) * self.charging_s
        scale = float(np.max(np.maximum(self.powers_w(own), 1.0) * self.charging_s))
        c.add("charger grid energy max (P_c t_c)", g - limit, "J", scale, where)
        c.add("charger grid energy >= 0", -g, "J", scale, where)
        if self.common:
            c.add("common charger power >= 0", -self.powers_w(own)[:1], "W", c.rated, where[:1])
        q = battery_gain_j(veh, g, self.charging_s)
        c.add("charger feeds the auxiliary load", np.where(np.isnan(q), 1.0, 0.0), "", 1.0, where)
        c.add("battery charging power max", np.nan_to_num(q, nan=0.0) / self.charging_s + veh.battery_power_min_w,
              "W", c.rated, where)

    def stop_energy_j(self, c, own) -> np.ndarray:
        """At a charging stop the battery gains Q over the charging time instead of draining
        the standing power for it: what that changes in the stop's energy (J, negative)."""
        veh = c.vehicle
        q = battery_gain_j(veh, own["charger_grid_energy_j"], self.charging_s)
        out = np.zeros(c.grid.stop_nodes.size)
        out[self.stops] = -(np.nan_to_num(q, nan=0.0) + veh.dwell_battery_power_w * self.charging_s)
        return out

    def figures(self, grid, vehicle, ev) -> dict:
        g = np.asarray(ev.own["charger_grid_energy_j"], float)
        charged = vehicle.charger_efficiency * g
        start, end = float(ev.battery_j[0]), ev.verification.battery_end_j
        used = start - end + float(np.sum(charged))
        out = {
            "grid_energy_kwh": float(np.sum(g)) / KWH_J,
            "charged_energy_kwh": float(np.sum(charged)) / KWH_J,
            "chargers": int(self.stops.size),
            "battery_energy_end_kwh": end / KWH_J,
            # what the bus used: the battery's drop and everything charged into it
            "battery_energy_used_kwh": used / KWH_J,
            "energy_kwh_per_km": (ev.verification.fuel_j + used) / KWH_J / (grid.length_m / 1e3),
            "charging_cost_eur": float(np.sum(g)) / KWH_J * vehicle.electricity_price_eur_per_kwh,
        }
        if self.common:
            out["charger_power_kw"] = float(self.powers_w(ev.own)[0]) / 1e3
        return out

    def table(self, grid, vehicle, ev) -> dict[str, np.ndarray]:
        """Per charger: where, its power and charging time, the grid energy, what reached the
        battery terminals, the battery's chemical gain and its energy before and after the
        stop (kWh)."""
        g = np.asarray(ev.own["charger_grid_energy_j"], float)
        q = battery_gain_j(vehicle, g, self.charging_s)
        arrive = ev.battery_j[grid.stop_nodes[self.stops]]
        after = _after_stops_j(grid, ev)[self.stops]
        return {
            "stop": self.stops,
            "position_m": grid.positions_m[grid.stop_nodes[self.stops]],
            "charger_kw": self.powers_w(ev.own) / 1e3,
            "charging_time_s": self.charging_s,
            "grid_energy_kwh": g / KWH_J,
            "charged_energy_kwh": vehicle.charger_efficiency * g / KWH_J,
            "battery_gain_kwh": q / KWH_J,
            "battery_arrival_kwh": arrive / KWH_J,
            "battery_departure_kwh": after / KWH_J,
        }


def _after_stops_j(grid: Grid, ev) -> np.ndarray:
    """The battery energy leaving each stop (J): on arrival at the next node plus what the
    segment after it took (its last stop: the verification's end)."""
    e = ev.battery_j
    out = np.empty(grid.stop_nodes.size)
    k = grid.stop_nodes[:-1]
    out[:-1] = e[k + 1] + ev.f_b_n[k] * grid.ds_m[k]
    out[-1] = ev.verification.battery_end_j
    return out


def exact_chargers(grid: Grid, vehicle: Vehicle) -> tuple[powertrains.Source, ...]:
    """The route's chargers' exact source, if any charges the battery."""
    stops, _, _ = charger_stops(grid.route, vehicle)
    return (ChargersExact(grid, vehicle),) if stops.size else ()


def charging_table(grid: Grid, vehicle: Vehicle, ev) -> dict[str, np.ndarray] | None:
    """``charging.csv``: a row per charger the battery took energy from (``ChargersExact.table``),
    None where the route has none (or the profile is not drivable)."""
    sources = exact_chargers(grid, vehicle)
    if not sources or not ev.drivable or "charger_grid_energy_j" not in ev.own:
        return None
    return sources[0].table(grid, vehicle, ev)


__all__ = ["ChargersExact", "battery_gain_j", "charger_stops", "charging_table", "exact_chargers"]
