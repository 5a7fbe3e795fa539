"""The continuation's graded coarse level (issue 28, item 2): the fine grid's own nodes near
every stop, a 4x coarser spacing elsewhere; its optimum lands nearer the fine one."""

import numpy as np
import pytest
from conftest import TOL, rel

import socp
import socp.core.continuation as cont
from socp.core.scp import ScpSolver, node_weights
from socp.errors import InputError
from socp.model import Vehicle, make_grid, route_from_mapping
from socp.model.grid import grid_on_nodes


def _same_grid(a, b):
    for name in ("s_m", "ds_m", "is_stop", "stop_nodes", "interval", "v_max_mps", "v_min_mps", "payload_kg",
                 "budget_s", "dwell_s", "signal_nodes"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for name in ("node_percent", "inner_min_percent", "inner_max_percent", "mean_sin", "mean_cos"):
        assert np.array_equal(getattr(a.grades, name), getattr(b.grades, name)), name


def test_a_grid_on_make_grids_own_nodes_is_that_grid(short_route):
    signals = route_from_mapping({
        "name": "signal line", "stops": [{"position_m": 0.0}, {"position_m": 900.0, "max_time_s": 200.0}],
        "speed_limit": {"position_m": [0.0], "kmh": [50.0]},
        "signals": [{"position_m": 450.0, "t_first_green_s": 0.0, "green_s": 30.0, "red_s": 60.0}]})
    for route in (short_route, signals):
        for ds in (10.0, 37.0):
            grid = make_grid(route, ds)
            _same_grid(grid_on_nodes(route, grid.s_m), grid)
        fine = make_grid(route, 2.0)
        graded = cont.graded_coarse_grid(fine, Vehicle())
        assert np.array_equal(graded.s_m[graded.signal_nodes], fine.s_m[fine.signal_nodes])
    with pytest.raises(InputError, match="every stop and signal must be a grid node"):
        grid_on_nodes(signals, np.array([0.0, 300.0, 900.0]))


def test_graded_nodes_keep_the_fine_nodes_near_stops_and_every_fourth_elsewhere(short_route):
    fine = make_grid(short_route, 2.0)
    near = cont.NEAR_STOP_COARSE_SEGMENTS * 4 * 2.0
    grid = cont.graded_coarse_grid(fine, Vehicle())
    assert np.all(np.isin(grid.s_m, fine.s_m)) and np.array_equal(grid.s_m[grid.stop_nodes], fine.s_m[fine.stop_nodes])
    stops = fine.s_m[fine.stop_nodes]
    close = np.min(np.abs(fine.s_m[:, None] - stops[None, :]), axis=1) <= near
    assert np.all(np.isin(fine.s_m[close], grid.s_m))
    # both fine nodes around every step of the speed limit of 1 m/s or more (the short line's
    # limit steps 50 -> 30 -> 60 km/h, a fine segment holding each)
    steps = short_route.speed_limit_positions_m[1:]
    held = np.searchsorted(fine.s_m, steps, side="right") - 1
    assert steps.size and np.all(np.isin(fine.s_m[np.concatenate([held, held + 1])], grid.s_m))
    assert np.array_equal(cont.limit_step_nodes(fine), np.unique(np.concatenate([held, held + 1])))
    # away from the stops (both ends) and those steps' nodes, four fine segments a coarse one
    dist = np.min(np.abs(grid.s_m[:, None] - stops[None, :]), axis=1)
    at_step = np.isin(grid.s_m, fine.s_m[cont.limit_step_nodes(fine)])
    ends_at_step = np.zeros(grid.n_segments, dtype=bool)
    ends_at_step[np.flatnonzero(at_step[1:])] = True  # the piece before a step ends there
    far = (dist[:-1] > near) & (dist[1:] > near) & ~at_step[:-1] & ~ends_at_step
    fine_ds = fine.ds_m[np.searchsorted(fine.s_m, grid.s_m[:-1][far])]
    assert far.sum() > 100 and np.allclose(grid.ds_m[far], 4 * fine_ds)
    assert np.max(grid.ds_m) <= 4 * np.max(fine.ds_m) * (1 + 1e-12) and grid.n_nodes < fine.n_nodes / 2


def test_the_graded_level_lands_nearer_the_fine_optimum_and_the_optimum_is_the_same(short_route, monkeypatch):
    """Against the uniform 4x level: eq. (25)'s delta to the fine optimum at least 2.5x smaller
    (0.020 against 0.071 m/s measured on the short line at 2 m; 0.0069 against 0.082 on the
    built-in line), and the fine grid from it reaches the direct solve's optimum."""
    vehicle, fine = Vehicle(), make_grid(short_route, 2.0)
    direct = socp.solve(short_route, ds=2.0, continuation=False)
    w = node_weights(fine)

    def landed(grid):
        level = ScpSolver(grid, vehicle).run(cont.COARSE_EPS_FACTOR * 1e-3, 30, evaluate=False)
        v = cont.interpolate_speed(level, fine)
        return float(np.sum(np.abs(v - direct.speed_mps) * w) / fine.length_m)

    graded, uniform = landed(cont.graded_coarse_grid(fine, vehicle)), landed(cont._coarse_grid(short_route, vehicle, 8.0))
    assert graded < uniform / 2.5
    monkeypatch.setattr(cont, "CONTINUATION_MIN_NODES", 200)  # the short line at 2 m has 701 nodes
    res = socp.solve(short_route, ds=2.0)
    assert res.ok and direct.ok and res.coarse is not None and res.coarse.grid.n_nodes < fine.n_nodes / 2
    assert abs(res.history[0].delta_mps - graded) < 0.1 * graded  # the delta the fine grid sees first
    assert rel(res.summary()["fuel_mj"], direct.summary()["fuel_mj"]) < TOL["scp_from_another_start"]


def test_the_levels_below_keep_the_near_stop_nodes_and_are_sparser_elsewhere(short_route, monkeypatch):
    fine, vehicle = make_grid(short_route, 0.5), Vehicle()
    handed = cont.graded_coarse_grid(fine, vehicle)
    assert cont.lower_grids(fine, vehicle, handed) == [] or handed.n_nodes >= cont.LOWER_MIN_NODES
    monkeypatch.setattr(cont, "LOWER_MIN_NODES", 300)
    lower = cont.lower_grids(fine, vehicle, handed)
    assert len(lower) >= 1
    stops = fine.s_m[fine.stop_nodes]
    near = cont.NEAR_STOP_COARSE_SEGMENTS * cont.CONTINUATION_FACTOR * 0.5
    close = fine.s_m[np.min(np.abs(fine.s_m[:, None] - stops[None, :]), axis=1) <= near]
    above = handed
    for grid in reversed(lower):  # the level nearest the handed one first
        assert above.n_nodes >= cont.LOWER_MIN_NODES and grid.n_nodes <= cont.LOWER_SHARE_MAX * above.n_nodes
        assert np.all(np.isin(close, grid.s_m)) and np.all(np.isin(grid.s_m, above.s_m))
        assert np.array_equal(grid.s_m[grid.stop_nodes], stops)
        assert np.max(grid.ds_m) > np.max(above.ds_m) * 3.5  # CONTINUATION_FACTOR times sparser away from stops
        above = grid
    assert above.n_nodes < cont.LOWER_MIN_NODES or cont.graded_coarse_grid(
        fine, vehicle, cont.CONTINUATION_FACTOR ** (len(lower) + 2), near_factor=cont.CONTINUATION_FACTOR
    ).n_nodes > cont.LOWER_SHARE_MAX * above.n_nodes  # the loop stopped for one of its two reasons


def test_a_level_below_the_graded_one_gives_the_same_optimum(short_route, monkeypatch):
    """The fine grid from three levels (two below the graded one) reaches the direct solve's
    optimum; a coarse level from a lower level's start may stop at its first solve."""
    direct = socp.solve(short_route, ds=1.0, continuation=False)
    monkeypatch.setattr(cont, "CONTINUATION_MIN_NODES", 200)
    monkeypatch.setattr(cont, "LOWER_MIN_NODES", 200)
    res = socp.solve(short_route, ds=1.0)
    levels = []
    r = res.coarse
    while r is not None:
        levels.append(r)
        r = r.coarse
    assert len(levels) >= 2 and all(a.grid.n_nodes > b.grid.n_nodes for a, b in zip(levels, levels[1:]))
    # the graded level's first solve is judged by eq. (25) (every coarse solve has the same tolerances)
    graded = levels[0]
    assert graded.converged and (graded.history[0].delta_mps > cont.COARSE_EPS_FACTOR * 1e-3 or graded.iterations == 1)
    assert res.ok and direct.ok
    assert rel(res.summary()["fuel_mj"], direct.summary()["fuel_mj"]) < TOL["scp_from_another_start"]
