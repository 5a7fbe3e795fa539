"""The grid's minimum-time profile (core/minimum_time.py) against the sources' limit as the
power balance and the exact check count it: the auxiliary load takes ``P_aux dt / ds`` of each
segment's force (``model.physics.source_force_max_n``), not ``P_aux / v`` at a node."""

import numpy as np
import pytest

import socp
from socp.core.minimum_time import minimum_time_profile
from socp.model import make_grid, route_from_mapping
from socp.model.physics import drag_coefficient_n_per_m2s2, effective_mass_kg, road_force_n, source_force_max_n


def _flat_line(length_m=3000.0, kmh=90.0):
    stops = [{"position_m": 0.0}, {"position_m": length_m, "max_time_s": 1e4}]
    return route_from_mapping({"name": "flat", "stops": stops, "speed_limit": {"position_m": [0.0], "kmh": [kmh]}})


def _segment_force_n(grid, vehicle, v):
    """The wheel force a segment needs along ``v`` (z linear on it): inertia, mean road force,
    drag at the mean z."""
    z = v**2
    return (effective_mass_kg(vehicle, grid) * np.diff(z) / (2 * grid.ds_m) + road_force_n(vehicle, grid)
            + drag_coefficient_n_per_m2s2(vehicle) * 0.5 * (z[:-1] + z[1:]))


@pytest.mark.parametrize("aux_kw", [0.0, 22.0, 40.0])
@pytest.mark.parametrize("ds", [10.0, 25.0])
def test_fastest_profile_stays_within_the_sources_with_the_auxiliary_share_of_each_segment(aux_kw, ds):
    """Old kernel: it subtracted P_aux at the node speed, so a power-limited acceleration
    (v_k+1 > v_k, dt / ds = 2 / (v_k + v_k+1) > 1 / v_k+1) asked the sources for more than
    they have (measured on the old kernel: 0.35 % at 22 kW and ds 10 m, 1.26 % at ds 25 m,
    7.2 % at 40 kW and ds 25 m). The profile must also touch that limit: it is the fastest one."""
    bus = socp.vehicle(auxiliary_power_kw=aux_kw)
    grid = make_grid(_flat_line(), ds)
    v, t_min = minimum_time_profile(grid, bus)
    assert np.all(np.isfinite(t_min))
    need = _segment_force_n(grid, bus, v)
    limit = source_force_max_n(bus, grid, v)
    moving = need > 0
    ratio = need[moving] / limit[moving]
    assert ratio.max() <= 1 + 1e-9, f"largest demand over the sources' limit: {ratio.max():.6f}"
    assert ratio.max() >= 0.99  # it accelerates at (up to the drag at the node) the sources' limit
