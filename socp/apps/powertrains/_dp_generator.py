"""The DP stage of a generator powertrain (``socp/apps/dp/``): the series hybrid, the
fuel-cell bus and the plug-in hybrid. The segment cost is the generator's fuel (diesel, or
the fuel-cell system's hydrogen: the same exact curve on the generator keys)
``a0 dt + a1 F_G ds + a2 F_G^2 ds vbar`` with ``F_G = max(0, y + R vf F_B^2 / V^2 - F_B)``
within ``[0, P_Gmax / vf]``; the states are the speed and the battery energy (the generator
and the battery share the demand). The end value (``dp.py``) prices the battery energy used
as the powertrain's objective does (nothing where charge-sustaining, its grid cost in fuel
on the plug-in) and a deficit below the end target by an exact penalty."""

from __future__ import annotations

import numpy as np

from ...model.physics import distance_mean_speed, segment_times_s


class GeneratorStage:
    def params(self, vehicle, p: np.ndarray) -> None:
        """Fill the kernels' generator entries of the parameter vector ``p``."""
        from ..dp import kernels as K  # numba: imported by the DP only

        p[K.PG_MAX] = vehicle.egu_power_max_w
        p[K.A0] = vehicle.fuel_a0_w
        p[K.A1] = vehicle.fuel_a1
        p[K.A2] = vehicle.fuel_a2_per_w

    def charge_penalty(self, vehicle) -> float:
        """Fuel per joule of battery deficit below the end target (J/J), an exact penalty.

        Storing one more joule costs at most ``(a1 + 2 a2 P_Gmax) (1 + 2 R |P_Bmin| / V^2)`` J of
        fuel on any segment where the EGU can charge (marginal EGU fuel times the marginal
        charging loss at the largest charging power); the penalty is twice that, so an optimal
        profile never ends with a deficit it could make up on the way."""
        v = vehicle
        marginal_fuel = v.fuel_a1 + 2.0 * v.fuel_a2_per_w * v.egu_power_max_w
        marginal_loss = 1.0 + 2.0 * v.battery_resistance_ohm * abs(v.battery_power_min_w) / v.battery_voltage_v**2
        return 2.0 * marginal_fuel * marginal_loss

    def idle_w(self, vehicle) -> float:
        """The cost rate of time while moving (W of fuel): the time multipliers' scale."""
        return vehicle.fuel_a0_w

    def speed_only(self, vehicle, reach) -> tuple[bool, str]:
        """Whether the DP can do without the battery state, and why (never: the generator and
        the battery share the demand)."""
        return False, "speed and battery energy (the generator and the battery share the demand)"

    def fuel_j(self, vehicle, grid, v: np.ndarray, f_g: np.ndarray) -> float:
        """The fuel of a path's own split (J)."""
        dt = segment_times_s(grid, v)
        return float(np.sum(vehicle.fuel_a0_w * dt + grid.ds_m * (vehicle.fuel_a1 * f_g + vehicle.fuel_a2_per_w * f_g**2
                                                                    * distance_mean_speed(v))))


GENERATOR_STAGE = GeneratorStage()
