"""The physical reading of a power split: every battery-loss cone tight.

The fixed-speed problem relaxes the power balance ``supply + F_B = demand(F_M) + aux + loss``
to ``>=`` (docs/method.md, section 6). Where the relaxation is slack (a braking segment at the
battery's charging limit or its full window, where nothing can take more energy) the split
between the friction brake and the slack is free, and the interior-point method stops at an
arbitrary point between them: energy the result books as battery loss but physics books as
friction. Here each slack segment's EM force is raised until its balance holds with equality,
in closed form (the EM's demand ``max(eta F_M, F_M / eta)`` is increasing, so it inverts);
``F_G``, ``F_B`` and the powertrain's own sources stay, so the battery trajectory and the
objective do not move; the friction brake ``F_M - F_t`` takes the difference.
"""

from __future__ import annotations

import numpy as np

from ..model import Grid, Vehicle
from ..model.physics import em_force_bounds_n, segment_times_s
from . import stops


def tightened_em_force_n(grid: Grid, vehicle: Vehicle, v_mps: np.ndarray, f_m, f_g, f_b, own: dict | None) -> np.ndarray:
    """``F_M`` (N per segment) with the power balance tight at each segment's faster node
    wherever it was slack; unchanged elsewhere, and never above the EM's exact upper limit."""
    v = np.asarray(v_mps, float)
    f_m = np.asarray(f_m, float)
    eta = vehicle.em_efficiency
    v_fast = np.maximum(v[:-1], v[1:])
    aux = vehicle.auxiliary_power_w * segment_times_s(grid, v) / grid.ds_m
    supply = stops.accounting(grid, vehicle).supply_n(np.asarray(f_g, float), own or {})
    f_b = np.asarray(f_b, float)
    # the EM's electric demand the sources leave after the auxiliary load and the battery loss
    y = supply + f_b - aux - vehicle.battery_resistance_ohm * v_fast * f_b**2 / vehicle.battery_voltage_v**2
    tight = np.where(y < 0, y / eta, y * eta)  # the inverse of max(eta F, F / eta)
    hi = em_force_bounds_n(vehicle, grid, v)[1]
    return np.where(tight > f_m, np.minimum(tight, np.maximum(hi, f_m)), f_m)
