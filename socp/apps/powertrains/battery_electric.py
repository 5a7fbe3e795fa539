"""The battery-electric bus in the applications: its battery energy bought from the grid
through the charger; its DP stage (``socp validate-dp``): no generator, the objective the
battery energy used. Where the window cannot bind (``dp.battery_reach``: the battery can
neither rise above the window's top nor fall to its floor on this route) the DP needs only
the speed state: the battery covers the whole demand with the smallest feasible force.
Where it might, the battery state is kept (the generator's kernels with no generator)."""

from __future__ import annotations

import numpy as np

from ...model.powertrains.battery_electric import BATTERY_ELECTRIC
from ...model.units import KWH_J
from . import Apps, Costs, register


class BatteryStage:
    # battery energy per joule below the end floor (J/J): no generator can make a deficit up,
    # so this only keeps the DP off it; a result below the floor fails the verification
    DEFICIT_PENALTY = 100.0
    # the time multipliers' scale where the auxiliary load is smaller (W)
    TIME_SCALE_W = 10e3

    def params(self, vehicle, p: np.ndarray) -> None:
        """No generator: its limit and fuel curve are nought in the kernels."""
        from ..dp import kernels as K  # numba: imported by the DP only

        p[K.PG_MAX] = p[K.A0] = p[K.A1] = p[K.A2] = 0.0

    def charge_penalty(self, vehicle) -> float:
        return self.DEFICIT_PENALTY

    def idle_w(self, vehicle) -> float:
        """The scale of the time multipliers (W of battery power): time costs the auxiliary load."""
        return max(vehicle.auxiliary_power_w, self.TIME_SCALE_W)

    def speed_only(self, vehicle, reach) -> tuple[bool, str]:
        """Speed only where the window cannot bind: the battery's reach above its start is
        within the room to the window's top and its reach below within the room to the
        window's bottom and the end floor."""
        room_up = vehicle.battery_energy_max_j - vehicle.battery_start_j
        room_down = vehicle.battery_start_j - max(vehicle.battery_energy_min_j, vehicle.battery_end_min_j)
        kwh = lambda x: f"{x / KWH_J:.3g} kWh"  # noqa: E731
        facts = (f"the battery can rise at most {kwh(reach.up_j)} above its start charge with {kwh(room_up)} of room, "
                 f"and fall at most {kwh(reach.down_j)} with {kwh(room_down)} to its floor")
        if reach.up_j <= room_up and reach.down_j <= room_down:
            return True, f"speed only: the battery window cannot bind ({facts})"
        return False, f"speed and battery energy: the battery window might bind ({facts})"

    def fuel_j(self, vehicle, grid, v: np.ndarray, f_g: np.ndarray) -> float:
        return 0.0


BATTERY_STAGE = BatteryStage()

APPS = register(BATTERY_ELECTRIC, Apps(BATTERY_ELECTRIC, Costs(BATTERY_ELECTRIC), BATTERY_STAGE))
