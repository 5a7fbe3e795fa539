"""The one-call API."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..model import Route, Vehicle, make_grid

from ..errors import ScheduleError, SocpError
from .result import Result
from .reference import initial_reference, minimum_time_profile
from .scp import DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS, ScpSolver

DEFAULT_DS_M = 10.0
# Continuation: grids with more nodes than this first solve a grid CONTINUATION_FACTOR times
# coarser (recursively) and start from its optimum, so the fine grid needs fewer iterations.
CONTINUATION_MIN_NODES = 6000  # measured crossover on the built-in line: 5 529 nodes no gain, 7 374 nodes -12 %
CONTINUATION_FACTOR = 4.0


# A coarse grid is slower than the fine one (its speed limits are conservative over longer
# segments, its accelerations coarser): a budget it cannot meet is relaxed to this factor
# times its own minimum time. It only shapes the fine grid's first reference.
COARSE_BUDGET_SLACK = 1.02


def _coarse_grid(route, vehicle, ds):
    grid = make_grid(route, ds)
    _, t_min = minimum_time_profile(grid, vehicle)
    if not np.all(np.isfinite(t_min)):
        raise ScheduleError("continuation: a coarse interval cannot be driven", [])
    budget = np.maximum(grid.budget_s, COARSE_BUDGET_SLACK * t_min)
    return dataclasses.replace(grid, budget_s=budget)


def _coarse_level(route, vehicle, ds, eps_mps, max_iterations, clarabel_settings) -> Result:
    """The speed of a continuation level: SCP only, no exact evaluation (recursively)."""
    grid = _coarse_grid(route, vehicle, ds)
    if grid.n_nodes < CONTINUATION_MIN_NODES:
        return ScpSolver(grid, vehicle, **clarabel_settings).run(eps_mps, max_iterations, evaluate=False, release=True)
    coarser = _coarse_level(route, vehicle, CONTINUATION_FACTOR * ds, eps_mps, max_iterations, clarabel_settings)
    solver = ScpSolver(grid, vehicle, v_ref=_interpolate(coarser, grid), force_guess_n=_forces_on(coarser, grid),
                       **clarabel_settings)
    result = solver.run(eps_mps, max_iterations, evaluate=False, release=True)
    result.coarse = coarser
    result.solve_time_s += coarser.solve_time_s
    return result


def _interpolate(coarse: Result, grid) -> np.ndarray:
    """v^2 is linear in distance under constant acceleration: interpolate it, not v (which
    goes like sqrt(s) off a stop and would start the fine grid far too slow there)."""
    v = np.sqrt(np.interp(grid.s_m, coarse.grid.s_m, coarse.speed_mps**2))
    v[grid.is_stop] = 0.0
    return v


def _forces_on(coarse: Result, grid) -> tuple:
    """The coarse level's segment forces on the fine segments (the coarse segment holding
    each fine midpoint): where they are far from a limit, the fine optimum is too."""
    mid = 0.5 * (grid.s_m[:-1] + grid.s_m[1:])
    k = np.clip(np.searchsorted(coarse.grid.s_m, mid) - 1, 0, coarse.grid.n_segments - 1)
    ev = coarse.optimum
    return ev.f_m_n[k], ev.f_g_n[k], ev.f_b_n[k]


def solve(route: Route, vehicle: Vehicle | None = None, ds: float = DEFAULT_DS_M, *,
          v_ref: np.ndarray | None = None, eps_mps: float = DEFAULT_EPS_MPS,
          max_iterations: int = DEFAULT_MAX_ITERATIONS, continuation: bool = True, **clarabel_settings) -> Result:
    """Filter ``route`` for ``vehicle``: the fuel-optimal profile the vehicle follows exactly.

    Parameters
    ----------
    route : Route
        Stops, speed limits, grade and time budgets (``model.load_route`` reads a TOML file).
    vehicle : Vehicle, optional
        Defaults to the series-hybrid city bus of DESIGN.md.
    ds : float
        Target node spacing in metres; every stop is a node.
    v_ref : array, optional
        Initial reference speed (m/s) at every node; derived automatically when omitted.
    eps_mps, max_iterations
        SCP stopping rule, eq. (25), and iteration limit (on the requested grid).
    continuation : bool
        On grids of more than ``CONTINUATION_MIN_NODES`` nodes, start from the optimum of a
        coarser grid (its result is ``result.coarse``); the table's reference column stays
        the automatic reference of the requested grid.

    Returns
    -------
    Result
        ``result.ok`` is True only when SCP converged and the exact re-check passed.
    """
    vehicle = vehicle or Vehicle()
    grid = make_grid(route, ds)
    if v_ref is not None or not continuation or grid.n_nodes < CONTINUATION_MIN_NODES:
        solver = ScpSolver(grid, vehicle, v_ref=v_ref, **clarabel_settings)
        return solver.run(eps_mps=eps_mps, max_iterations=max_iterations, release=True)
    # continuation: the coarse optimum (itself solved the same way) is the fine reference;
    # the stopping rule and the tight tolerance are then met on the fine grid
    try:
        coarse = _coarse_level(route, vehicle, CONTINUATION_FACTOR * float(np.mean(grid.ds_m)), eps_mps,
                               max_iterations, clarabel_settings)
    except SocpError as exc:
        # a coarse grid can be infeasible where the fine one is not (a short interval on
        # too few nodes): solve the requested grid directly
        result = ScpSolver(grid, vehicle, **clarabel_settings).run(eps_mps=eps_mps, max_iterations=max_iterations,
                                                                  release=True)
        result.notes.append(f"continuation skipped: the coarser grid failed ({exc})")
        return result
    v_coarse = _interpolate(coarse, grid)
    solver = ScpSolver(grid, vehicle, v_ref=v_coarse, table_reference=initial_reference(grid, vehicle),
                       force_guess_n=_forces_on(coarse, grid), **clarabel_settings)
    result = solver.run(eps_mps=eps_mps, max_iterations=max_iterations, release=True)
    result.coarse = coarse
    result.solve_time_s += coarse.solve_time_s
    return result
