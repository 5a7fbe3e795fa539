"""The exact side of the generator (diesel engine-generator unit or fuel-cell system):
``F_G >= 0``, its power within ``[0, P_Gmax]`` at both end nodes, its force in the power
balance, and its fuel ``a0 dt + a1 F_G ds + a2 F_G^2 ds vbar`` recomputed at the true speed
(``vbar`` the distance-mean speed, exact for z linear on a segment)."""

from __future__ import annotations

import numpy as np

from ...model.physics import distance_mean_speed
from ...model.units import KWH_J
from . import Source


class Generator(Source):
    def checks(self, c, f_g, own) -> None:
        name = c.vehicle.kind.generator_name or "generator"  # in the bus's words: EGU, fuel-cell system
        c.add(f"{name} force >= 0", -f_g, "N", c.f_scale, c.s_seg)
        c.power(f"{name} power", f_g, 0.0, c.vehicle.egu_power_max_w)

    def fuel_j(self, c, f_g):
        veh, grid = c.vehicle, c.grid
        return (veh.fuel_a0_w * c.dt + veh.fuel_a1 * f_g * grid.ds_m
                + veh.fuel_a2_per_w * f_g**2 * grid.ds_m * distance_mean_speed(c.v))

    def figures(self, grid, vehicle, ev) -> dict:
        """Its fuel (MJ of fuel energy) and the electric energy it generated (kWh)."""
        return {"fuel_mj": ev.verification.fuel_j / 1e6, "egu_energy_kwh": float(np.sum(ev.f_g_n * grid.ds_m)) / KWH_J}


GENERATOR = Generator()
