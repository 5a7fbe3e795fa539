"""A route's chargers in the assembled problems: a source the stops bring (``stops.py``).

At each charging stop ``i`` (``model/stops.py``: its grid-side power ``P_c`` and charging
time ``t_c``, the dwell or layover less the connection time) two columns, in kJ:

- ``G_i``, the grid energy drawn: ``0 <= G_i <= P_c t_c``; with a common power (``socp day
  --min-charger``) ``G_i <= P t_c`` for one more column ``P >= 0`` (kW), which the objective
  makes as small as the route allows; sized (``socp size``'s ``charger_kw``,
  ``model.chargers.ChargerSizing``) ``P`` stays within its bounds and costs its price;
- ``X_i``, what the charge changes in the battery energy standing there costs: the battery
  gains ``Q_i = X_i - P_s t_c`` chemically over the charging time, where ``P_s t_c`` is what
  standing for that time would have drained (``P_s``, the auxiliary load's chemical power at
  a standstill, ``Vehicle.dwell_battery_power_w``). So ``X = 0`` is no charge at all, and the
  stop's energy is ``D_i - X_i`` (``Source.stop_terms``) in every row it enters.

The charger's terminal power ``eta G / t_c`` feeds the auxiliary load ``P_aux`` and the
battery, whose internal loss is ``R (Q / t_c / V)^2 t_c`` (the chemical power ``V I``, the
same loss as while driving): ``eta G - P_aux t_c - Q >= k Q^2`` with ``k = R / (V^2 t_c)``,
a rotated cone ``(u + 1, u - 1, 2 sqrt(k) Q)``, ``u = eta G - P_aux t_c - Q``. With no grid
energy its tightest point is exactly the standing drain (``X = 0``). The battery's
charging limit bounds the chemical power: ``Q <= |P_B,min| t_c``. Nothing is bilinear:
``t_c`` is fixed.

Objective: the grid energy, valued as the powertrain values battery energy (a kJ of grid
energy is worth ``eta`` kJ of battery energy, as the depot's charge through the same
efficiency), times ``1 + CHARGE_PREMIUM``: where the battery's resistance makes the
charging loss vanish, depot and charger energy would cost the same and the split between
them would be flat; the premium makes it one (charge at a charger only what the day needs).
Between chargers the charging loss, convex in each charge, chooses the split.
"""

from __future__ import annotations

import numpy as np

from ..model.stops import StopEvents
from ..model.units import KJ, KWH_J
from .powertrains import Source

# Energy drawn at a charger counts this much dearer than the same energy charged at the
# depot (the deterministic split between them, module docstring).
CHARGE_PREMIUM = 1e-3
# The common power's weight in the objective (kJ per kW): far above what a kW more could
# save of energy, so the objective finds the smallest power first, then the least energy.
COMMON_POWER_WEIGHT_KJ_PER_KW = 1e4
KWH_KJ = KWH_J / KJ


class StopChargers(Source):
    """The route's chargers the bus charges at (``model/stops.py``'s ``charger_stops``)."""

    def __init__(self, events: StopEvents):
        self.stops = events.charger_stops
        self.charging_s = events.charging_s[self.stops]
        self.power_kw = events.charger_w[self.stops] / 1e3
        self.common = bool(events.charger_common)
        self.sizing = events.charger_sizing if self.common else None
        self.standing_kw = events.standing_power_w / 1e3

    @property
    def n(self) -> int:
        return int(self.stops.size)

    def loss_per_kj2(self, vehicle) -> np.ndarray:
        """k per charger: the charging loss (kJ) is k Q^2 for a chemical gain Q (kJ)."""
        return KJ * vehicle.battery_resistance_ohm / (vehicle.battery_voltage_v**2 * self.charging_s)

    def columns(self, n_segments: int) -> dict[str, int]:
        cols = {"charger_grid": self.n, "charger_gain": self.n}
        if self.common:
            cols["charger_power"] = 1
        return cols

    def charging_stops(self, grid) -> np.ndarray:
        return self.stops

    def store_rows(self, ctx, cols) -> None:
        """G <= P_c t_c (or P t_c), G >= 0, the charging limit on X, P >= 0 (sized: within its bounds)."""
        t, m, tc = ctx.t, self.n, self.charging_s
        g, x = cols["charger_grid"], cols["charger_gain"]
        if self.common:
            r = t.rows(np.zeros(m)) + np.arange(m)
            t.add(r, g, 1.0)
            t.add(r, np.full(m, cols["charger_power"][0]), -tc)
            sized = self.sizing
            r = t.rows(np.zeros(1) if sized is None else np.array([-sized.lower_w / 1e3]))
            t.add(r, cols["charger_power"], -1.0)
            if sized is not None:
                r = t.rows(np.array([sized.upper_w / 1e3]))
                t.add(r, cols["charger_power"], 1.0)
        else:
            r = t.rows(self.power_kw * tc) + np.arange(m)
            t.add(r, g, 1.0)
        r = t.rows(np.zeros(m)) + np.arange(m)
        t.add(r, g, -1.0)
        charge_kw = -ctx.vehicle.battery_power_min_w / 1e3  # the battery's charging limit (chemical)
        r = t.rows((charge_kw + self.standing_kw) * tc) + np.arange(m)  # Q = X - P_s t_c <= limit t_c
        t.add(r, x, 1.0)

    def cone_rows(self, ctx, cols) -> None:
        """(u + L, u - L, 2 sqrt(k L) (X - P_s t_c)), u = eta G - P_aux t_c + P_s t_c - X: the
        rotated cone u L >= k L Q^2 at a scale L of the loss itself (the largest charge's),
        so that its two first entries are not nearly equal where the loss is thousands of kJ."""
        t, m, tc = ctx.t, self.n, self.charging_s
        veh = ctx.vehicle
        eta, aux_kw = veh.charger_efficiency, veh.auxiliary_power_w / 1e3
        base = (self.standing_kw - aux_kw) * tc  # u at G = X = 0
        k = self.loss_per_kj2(veh)
        q_max = (-veh.battery_power_min_w / 1e3) * tc  # the largest chemical gain (kJ)
        scale = np.maximum(k * q_max**2, 1.0)
        root = np.sqrt(k * scale)
        b = np.column_stack([base + scale, base - scale, -2.0 * root * self.standing_kw * tc]).ravel()
        r = t.rows(b) + 3 * np.arange(m)
        for off in (0, 1):
            t.add(r + off, cols["charger_grid"], -eta)
            t.add(r + off, cols["charger_gain"], 1.0)
        t.add(r + 2, cols["charger_gain"], -2.0 * root)

    def stop_terms(self, ctx, cols) -> list[tuple[int, np.ndarray, np.ndarray]]:
        x = cols["charger_gain"]
        return [(int(stop), x[i:i + 1], np.array([-1.0])) for i, stop in enumerate(self.stops)]

    def objective(self, ctx, cols, q):
        veh = ctx.vehicle
        value = ctx.lay.powertrain.battery_value(veh)  # of a kJ of battery energy
        q[cols["charger_grid"]] += value * veh.charger_efficiency * (1.0 + CHARGE_PREMIUM)
        if self.common:  # the smallest power first; a sized one at its price, in battery energy
            q[cols["charger_power"]] += (COMMON_POWER_WEIGHT_KJ_PER_KW if self.sizing is None
                                         else value * self.sizing.battery_kwh_per_kw * KWH_KJ)
        return np.zeros(0, dtype=np.int64), np.zeros(0), 0.0

    def values(self, cols, x) -> dict[str, np.ndarray]:
        out = {"charger_grid_energy_j": x[cols["charger_grid"]] * KJ,
               "charger_gain_j": x[cols["charger_gain"]] * KJ}
        if self.common:
            out["charger_power_w"] = x[cols["charger_power"]] * 1e3
        return out


def common_power_rows(problem) -> tuple[int, list[tuple[int, float]]]:
    """The common power's column ``P`` of an assembled problem with sized chargers, and its
    bound rows (``-P <= -lower``, ``P <= upper``: the rows with ``P`` alone) each with how its
    right-hand side moves with a bound (-1, +1)."""
    col = int(problem.layout.own["charger_power"][0])
    A = problem.A.tocsr()
    rows = np.flatnonzero(problem.A[:, col].toarray().ravel())
    alone = [int(r) for r in rows if A.indptr[r + 1] - A.indptr[r] == 1]
    return col, [(r, float(np.sign(A[r, col]))) for r in alone]


def stop_chargers(events: StopEvents) -> tuple[Source, ...]:
    """The chargers' source of a grid's stops, if any charges the battery."""
    return (StopChargers(events),) if events.charger_stops.size else ()


__all__ = ["CHARGE_PREMIUM", "COMMON_POWER_WEIGHT_KJ_PER_KW", "StopChargers", "common_power_rows", "stop_chargers"]
