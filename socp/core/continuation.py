"""Continuation: a fine grid starts from the optimum of a coarser one.

Grids with more than ``CONTINUATION_MIN_NODES`` nodes first solve a grid
``CONTINUATION_FACTOR`` times coarser (recursively) and hand the fine level a
:class:`~socp.core.start.Start`: the coarse speeds as first reference and the coarse
segment forces, at which the fine grid's first solve is already screened. The fine grid
then needs fewer SCP iterations; the stopping rule and the tight tolerance are met on it.
The level handed to the fine grid keeps the fine grid's own nodes near every stop
(``graded_coarse_grid``), where a uniformly coarse grid's optimum differs most; the levels
below it, only its start, keep those nodes too and are sparser elsewhere (``lower_grids``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import ScheduleError
from ..model import Grid, Route, Vehicle, make_grid
from ..model.grid import grid_on_nodes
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
# The level handed to the fine grid keeps every fine node within this many coarse spacings
# of a stop. A uniformly coarse optimum brakes into a stop (and leaves it) over its long
# last segments, loses time there and makes it up by cruising faster: measured on the
# built-in line at 2 m, its 8 m optimum lands 0.082 m/s (eq. (25)'s delta) from the fine
# one, +0.054 m/s of it a uniform offset; a subset of the fine nodes keeping those within 0,
# 8, 16, 32, 64 m of the stops (+0, +6, +12, +23, +47 % nodes) lands it 0.040, 0.016, 0.0099,
# 0.0065, 0.0049 m/s away (bench/results/prolongation_graded.txt): from 32 m on within 10 eps,
# so that the fine grid's second solve is tight and meets eq. (25) (it contracts by ~0.045).
NEAR_STOP_COARSE_SEGMENTS = 4.0
# It keeps both fine nodes around every step of the speed limit of at least this much. A
# coarse segment holding a step takes its lower limit over its whole length (model/grid.py):
# up to 8 m of a step where the fine grid's lowers it for 2 m. Measured at 2 m, the coarse
# optimum's delta to the fine one: built-in line 0.0069 -> 0.0037 m/s (+25 nodes), ftp75
# (a step every 25 m, 69 of them >= 1 m/s) 0.020 -> 0.0067 (+36 nodes; all 710 steps kept:
# 0.0047, +574 nodes); the next fine delta 0.00067 -> 0.00029 on the built-in line
LIMIT_STEP_MIN_MPS = 1.0
# Below the level handed to the fine grid, levels CONTINUATION_FACTOR times sparser again away
# from the stops, keeping the same fine nodes near them (the graded level's first solve from
# a uniform level's optimum is as far off as from the automatic reference: deltas 0.31 and
# 1.07 m/s, the near-stop driving dominating), while a level above has at least
# LOWER_MIN_NODES nodes and the next has at most LOWER_SHARE_MAX of its nodes. Measured at 2 m
# on the built-in line: 1 546 nodes below 3 445, three solves there (0.62 s) and one on the
# graded level (delta 0.018 m/s) instead of three; the coarse levels 1.57 -> 1.16 s, the first
# fine delta 0.0037 -> 0.0028 m/s; on five held-out lines (bench/lines_2m.py) 0.12-0.43 s less
LOWER_MIN_NODES = 2000
LOWER_SHARE_MAX = 0.6


def wants_continuation(grid: Grid) -> bool:
    return grid.n_nodes >= CONTINUATION_MIN_NODES


def _coarse_grid(route: Route, vehicle: Vehicle, ds: float) -> Grid:
    return _relaxed(make_grid(route, ds), vehicle)


def _relaxed(grid: Grid, vehicle: Vehicle) -> Grid:
    """``grid`` with each budget (and arrive-by) it cannot meet relaxed (COARSE_BUDGET_SLACK)."""
    _, t_min = minimum_time_profile(grid, vehicle)
    if not np.all(np.isfinite(t_min)):
        raise ScheduleError("continuation: a coarse interval cannot be driven", [])
    budget = np.maximum(grid.budget_s, COARSE_BUDGET_SLACK * t_min)
    drive_by = grid.drive_by_s
    if drive_by is not None:  # an arrive-by likewise, against the minimum driving time before it
        drive_by = np.maximum(drive_by, COARSE_BUDGET_SLACK * np.concatenate([[0.0], np.cumsum(t_min)]))
    return dataclasses.replace(grid, budget_s=budget, drive_by_s=drive_by)


def graded_nodes(fine: Grid, factor: int, near_m: float) -> np.ndarray:
    """A subset of ``fine``'s node positions: every stop and signal, both nodes around each
    step of the speed limit (``limit_step_nodes``), every node within ``near_m`` of a stop,
    and elsewhere every ``factor``-th node of each piece between two of those breakpoints
    (counted from the piece's start)."""
    k = np.arange(fine.n_nodes)
    brk = np.zeros(fine.n_nodes, dtype=bool)
    brk[fine.stop_nodes] = True
    brk[limit_step_nodes(fine)] = True
    if fine.signal_nodes is not None and fine.signal_nodes.size:
        brk[fine.signal_nodes] = True
    piece_start = np.maximum.accumulate(np.where(brk, k, 0))
    stops = fine.s_m[fine.stop_nodes]
    nxt = np.clip(np.searchsorted(stops, fine.s_m), 0, stops.size - 1)
    near = np.minimum(np.abs(fine.s_m - stops[nxt]), np.abs(fine.s_m - stops[np.maximum(nxt - 1, 0)]))
    keep = brk | (near <= near_m * (1 + 1e-12)) | ((k - piece_start) % factor == 0)
    return fine.s_m[keep]


def limit_step_nodes(fine: Grid) -> np.ndarray:
    """Both end nodes of each of ``fine``'s segments that hold a step of the speed limit of
    at least ``LIMIT_STEP_MIN_MPS``."""
    route = fine.route
    big = np.abs(np.diff(route.speed_limit_mps)) >= LIMIT_STEP_MIN_MPS
    steps = route.speed_limit_positions_m[1:][big] - route.stop_positions_m[0]
    steps = steps[(steps > 0) & (steps < fine.s_m[-1])]
    seg = np.searchsorted(fine.s_m, steps, side="right") - 1
    return np.unique(np.concatenate([seg, seg + 1]))


def graded_coarse_grid(fine: Grid, vehicle: Vehicle, factor: float = CONTINUATION_FACTOR,
                       near_factor: float | None = None) -> Grid:
    """A coarse level of ``fine``: its nodes, ``factor`` times sparser away from the stops,
    all of them within ``NEAR_STOP_COARSE_SEGMENTS`` spacings of ``near_factor`` (default
    ``factor``) times ``fine``'s of a stop; budgets relaxed as on every coarse level."""
    near = NEAR_STOP_COARSE_SEGMENTS * (factor if near_factor is None else near_factor) * float(np.mean(fine.ds_m))
    return _relaxed(grid_on_nodes(fine.route, graded_nodes(fine, int(round(factor)), near)), vehicle)


def lower_grids(fine: Grid, vehicle: Vehicle, handed: Grid) -> list[Grid]:
    """The levels below ``handed`` (the level handed to ``fine``), coarsest first: each
    ``CONTINUATION_FACTOR`` times sparser than the one above away from the stops, with the
    same fine nodes near them, while the level above has ``LOWER_MIN_NODES`` nodes or more
    and the new one at most ``LOWER_SHARE_MAX`` of its nodes."""
    levels, factor = [handed], CONTINUATION_FACTOR
    while levels[-1].n_nodes >= LOWER_MIN_NODES:
        factor *= CONTINUATION_FACTOR
        grid = graded_coarse_grid(fine, vehicle, factor, near_factor=CONTINUATION_FACTOR)
        if grid.n_nodes > LOWER_SHARE_MAX * levels[-1].n_nodes:
            break
        levels.append(grid)
    return levels[:0:-1]


def coarse_start(vehicle: Vehicle, fine: Grid, eps_mps: float, max_iterations: int,
                 clarabel_settings: dict, progress=None) -> Start:
    """Solve the coarser levels (SCP only, no exact evaluation) and hand ``fine`` its start;
    raises :class:`SocpError` if a coarse level fails. The level next to ``fine`` is graded
    (``graded_coarse_grid``), and so are the levels below it (``lower_grids``)."""
    grid = graded_coarse_grid(fine, vehicle)
    level = None
    # screened from its first solution on, even from the automatic reference: rows screened
    # there that bind later (a deceleration row 4 m before a stop on the built-in line at
    # 2 m) are put back for the next solve, the solve that violates them kept (a coarse
    # level only shapes a start, ``_solve_level``): measured at 2 m, the second and third
    # solves of the graded level 0.36-0.41 s against 0.51-0.61 s, the same iterations
    for coarse in lower_grids(fine, vehicle, grid) + [grid]:
        level = _solve_level(coarse, vehicle, None if level is None else _start_on(level, coarse), eps_mps,
                             max_iterations, clarabel_settings, progress)
    return _start_on(level, fine)


# The interior-point tolerances of every solve of a coarse level (the user's settings win):
# its optimum only shapes the fine grid's first reference, and its 30 eps are far above a
# loose solve's noise. Measured at 2 m: the graded level's last solve 24-27 interior-point
# iterations against 28 at 1e-8, the fine iterations the same, fuel 1e-10 apart; 1e-5 saved
# one more iteration a solve (not taken: within the noise)
COARSE_SETTINGS = {"tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6, "tol_feas": 1e-6, "tol_ktratio": 1e-5}


def _solve_level(grid, vehicle, start, eps_mps, max_iterations, clarabel_settings, progress) -> Result:
    settings = {**COARSE_SETTINGS, **clarabel_settings}
    solver = ScpSolver(grid, vehicle, start=start, **settings)
    # a solution that violates rows screening left out is kept (they are back for the next
    # solve), not solved again: on ftp75 at 2 m that repeat had been a third of the level
    solver.relaxed_steers = True
    # every solve of a coarse level has the same tolerances (COARSE_SETTINGS), so eq. (25) is
    # judged on each, the first from a lower level's start too (tight_start): measured at 2 m,
    # the graded level's one solve from the level below (delta 0.018 m/s) instead of two
    result = solver.run(COARSE_EPS_FACTOR * eps_mps, max_iterations, evaluate=False, release=True,
                        progress=progress, tight_start=True if start is not None else None)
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
