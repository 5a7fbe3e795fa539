"""Continuation: a fine grid starts from the optimum of a coarser one.

Grids with more than ``CONTINUATION_MIN_NODES`` nodes first solve a grid
``CONTINUATION_FACTOR`` times coarser (recursively) and hand the fine level a
:class:`~socp.core.start.Start`: the coarse speeds as first reference and the coarse
segment forces, at which the fine grid's first solve is already screened. The fine grid
then needs fewer SCP iterations; the stopping rule and the tight tolerance are met on it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import ScheduleError
from ..model import Grid, Route, Vehicle, make_grid
from .minimum_time import minimum_time_profile
from .result import Result
from .scp import ScpSolver
from .start import Start

CONTINUATION_MIN_NODES = 6000  # measured crossover on the built-in line: 5 529 nodes no gain, 7 374 nodes -12 %
CONTINUATION_FACTOR = 4.0
# A coarse grid is slower than the fine one (its speed limits are conservative over longer
# segments, its accelerations coarser): a budget (or arrive-by) it cannot meet is relaxed to this factor
# times its own minimum time. It only shapes the fine grid's first reference.
COARSE_BUDGET_SLACK = 1.02
# Coarse levels only shape the fine grid's first reference: they stop at eq. (25) with this
# many times the fine grid's eps. Their own SCP error is then far below the discretisation's
# difference to the fine grid (0.03-0.08 m/s, the first fine delta). Measured on the built-in
# line: 10 instead of 1 saved one coarse solve at 2 m; 30 instead of 10 one more at 2 m and
# at 1 m (4 -> 3 solves of the 4x level, -7 % and -8 % CPU time), the first fine deltas
# 0.081 -> 0.0815 and 0.034 -> 0.033 m/s, the fine grid's iterations the same, its optimum
# the same fixed point to eps (fuel 3e-8 apart); Braunschweig at 1 m unchanged.
COARSE_EPS_FACTOR = 30.0


def wants_continuation(grid: Grid) -> bool:
    return grid.n_nodes >= CONTINUATION_MIN_NODES


def _coarse_grid(route: Route, vehicle: Vehicle, ds: float) -> Grid:
    grid = make_grid(route, ds)
    _, t_min = minimum_time_profile(grid, vehicle)
    if not np.all(np.isfinite(t_min)):
        raise ScheduleError("continuation: a coarse interval cannot be driven", [])
    budget = np.maximum(grid.budget_s, COARSE_BUDGET_SLACK * t_min)
    drive_by = grid.drive_by_s
    if drive_by is not None:  # an arrive-by likewise, against the minimum driving time before it
        drive_by = np.maximum(drive_by, COARSE_BUDGET_SLACK * np.concatenate([[0.0], np.cumsum(t_min)]))
    return dataclasses.replace(grid, budget_s=budget, drive_by_s=drive_by)


def coarse_start(route: Route, vehicle: Vehicle, fine: Grid, eps_mps: float, max_iterations: int,
                 clarabel_settings: dict, progress=None) -> Start:
    """Solve the coarser levels (SCP only, no exact evaluation) and hand ``fine`` its start;
    raises :class:`SocpError` if a coarse level fails."""
    coarse = _level(route, vehicle, CONTINUATION_FACTOR * float(np.mean(fine.ds_m)), eps_mps, max_iterations,
                    clarabel_settings, progress)
    return _start_on(coarse, fine)


def _level(route, vehicle, ds, eps_mps, max_iterations, clarabel_settings, progress) -> Result:
    grid = _coarse_grid(route, vehicle, ds)
    start = None
    if wants_continuation(grid):
        start = _start_on(_level(route, vehicle, CONTINUATION_FACTOR * ds, eps_mps, max_iterations,
                                 clarabel_settings, progress), grid)
    result = ScpSolver(grid, vehicle, start=start, **clarabel_settings).run(
        COARSE_EPS_FACTOR * eps_mps, max_iterations, evaluate=False, release=True, progress=progress)
    if start is not None:
        result.coarse = start.source
        result.solve_time_s += start.source.solve_time_s
    return result


def _start_on(coarse: Result, grid: Grid) -> Start:
    return Start(v_ref_mps=interpolate_speed(coarse, grid), forces_n=forces_on(coarse, grid), source=coarse)


def interpolate_speed(coarse: Result, grid: Grid) -> np.ndarray:
    """v^2 is linear in distance under constant acceleration: interpolate it, not v (which
    goes like sqrt(s) off a stop and would start the fine grid far too slow there)."""
    v = np.sqrt(np.interp(grid.s_m, coarse.grid.s_m, coarse.speed_mps**2))
    v[grid.is_stop] = 0.0
    return v


def forces_on(coarse: Result, grid: Grid) -> tuple:
    """The coarse level's segment forces on the fine segments (the coarse segment holding
    each fine midpoint): where they are far from a limit, the fine optimum is too."""
    mid = 0.5 * (grid.s_m[:-1] + grid.s_m[1:])
    k = np.clip(np.searchsorted(coarse.grid.s_m, mid) - 1, 0, coarse.grid.n_segments - 1)
    ev = coarse.optimum
    return ev.f_m_n[k], ev.f_g_n[k], ev.f_b_n[k]
