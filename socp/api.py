"""The one-call API."""

from __future__ import annotations


import numpy as np

from model import Route, Vehicle, make_grid

from .result import Result
from .reference import initial_reference
from .scp import DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS, ScpSolver

DEFAULT_DS_M = 10.0
# Continuation: grids with more nodes than this first solve a grid CONTINUATION_FACTOR times
# coarser (recursively) and start from its optimum, so the fine grid needs fewer iterations.
CONTINUATION_MIN_NODES = 4000
CONTINUATION_FACTOR = 4.0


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
        return solver.run(eps_mps=eps_mps, max_iterations=max_iterations)
    # continuation: the coarse optimum (itself solved the same way) is the fine reference;
    # the stopping rule and the tight tolerance are then met on the fine grid
    coarse = solve(route, vehicle, CONTINUATION_FACTOR * float(np.mean(grid.ds_m)), eps_mps=eps_mps,
                   max_iterations=max_iterations, **clarabel_settings)
    # v^2 is linear in distance under constant acceleration: interpolate it, not v (which
    # goes like sqrt(s) off a stop and would start the fine grid far too slow there)
    v_coarse = np.sqrt(np.interp(grid.s_m, coarse.grid.s_m, coarse.speed_mps**2))
    v_coarse[grid.is_stop] = 0.0
    solver = ScpSolver(grid, vehicle, v_ref=v_coarse, table_reference=initial_reference(grid, vehicle),
                       **clarabel_settings)
    result = solver.run(eps_mps=eps_mps, max_iterations=max_iterations)
    result.coarse = coarse
    result.solve_time_s += coarse.solve_time_s
    return result
