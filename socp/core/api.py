"""One route, one solve: ``solve_route``. A route with traffic signals whose windows are
not chosen yet goes through ``socp.solve`` (``apps/solve.py``), which chooses them (a search
over solves of this function) and dispatches the rest here."""

from __future__ import annotations

import numpy as np

from ..defaults import DEFAULT_DS_M
from ..errors import InputError, SocpError
from ..model import Route, Vehicle, make_grid
from .ahead import ReferenceAhead
from .continuation import coarse_start, wants_continuation
from .grid_budgets import grid_for_budgets
from .reference import initial_reference
from .result import Result
from .scp import DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS, ScpSolver


def solve_route(route: Route, vehicle: Vehicle | None = None, ds: float = DEFAULT_DS_M, *,
          v_ref: np.ndarray | None = None, eps_mps: float = DEFAULT_EPS_MPS,
          max_iterations: int = DEFAULT_MAX_ITERATIONS, continuation: bool = True, progress=None,
          summary_ahead: bool = False, **clarabel_settings) -> Result:
    """Filter ``route`` for ``vehicle``: the fuel-optimal profile the vehicle follows exactly
    (``socp.solve`` takes the same arguments and also chooses traffic signals' windows).

    Parameters
    ----------
    route : Route
        Stops, speed limits, grade and time budgets (``socp.load_route`` reads a TOML file).
    vehicle : Vehicle, optional
        Defaults to the series-hybrid city bus (``socp.Vehicle()``).
    ds : float
        Target node spacing in metres; every stop is a node.
    v_ref : array, optional
        Initial reference speed (m/s) at every node; derived automatically when omitted.
    eps_mps, max_iterations
        SCP stopping rule, eq. (25), and iteration limit (on the requested grid).
    continuation : bool
        On grids of more than ``continuation.CONTINUATION_MIN_NODES`` nodes, start from the
        optimum of a coarser grid (its result is ``result.coarse``); the table's reference
        column stays the automatic reference of the requested grid.
    progress : callable, optional
        ``progress(stage, iteration)`` after every SCP iteration of every level (see
        :meth:`ScpSolver.run`); e.g. the CLI's progress line.
    summary_ahead : bool
        For a caller that will ask for the whole ``result.summary()`` (``socp run``): the
        reference column's exact drive runs on a thread beside the SCP, and the
        sensitivities beside the optimum's exact re-drive (``ahead.py``), so they cost
        little wall time where a core is free. The figures are the same either way.

    Returns
    -------
    Result
        ``result.ok`` is True only when SCP converged and the exact re-check passed. A route
        with traffic signals needs its plan (``Route.with_signal_plan``): each signal is then
        passed in its planned window, or halted at until its green start.
    """
    vehicle = vehicle or Vehicle()
    kwargs = dict(eps_mps=eps_mps, max_iterations=max_iterations, continuation=continuation, progress=progress,
                  summary_ahead=summary_ahead, **clarabel_settings)
    if route.signals is not None and route.signal_plan is None:
        raise InputError(f"route '{route.name}' has traffic signals without a chosen window each: socp.solve "
                         f"chooses them (apps/signals/), or give a plan (Route.with_signal_plan)")
    return _solve_route(route, vehicle, ds, v_ref=v_ref, **kwargs)


def _solve_route(route: Route, vehicle: Vehicle, ds: float, *, v_ref, eps_mps, max_iterations, continuation,
                 progress, summary_ahead=False, **clarabel_settings) -> Result:
    # a given reference fixes the grid (one speed per node of make_grid(route, ds))
    grid, refined = (make_grid(route, ds), []) if v_ref is not None else grid_for_budgets(route, vehicle, ds)
    result = solve_grid(vehicle, grid, v_ref=v_ref, eps_mps=eps_mps, max_iterations=max_iterations,
                        continuation=continuation, progress=progress, summary_ahead=summary_ahead, **clarabel_settings)
    result.notes[:0] = refined
    return result


def solve_grid(vehicle: Vehicle, grid, *, v_ref=None, start_ref=None, table_reference=None,
               eps_mps: float = DEFAULT_EPS_MPS, max_iterations: int = DEFAULT_MAX_ITERATIONS, continuation: bool = True,
               progress=None, summary_ahead: bool = False, **clarabel_settings) -> Result:
    """``grid`` solved, from a coarser level's optimum where it is fine enough
    (``continuation.wants_continuation``). ``v_ref``: the first reference, and no coarser
    level (the reference is the grid's); ``start_ref``: the first reference where there is
    no coarser level (the grid is coarse enough, or a coarse level failed; default the
    automatic reference); ``table_reference``: the table's reference column (default the
    automatic reference). ``socp filter`` gives both as the recorded driving."""
    run = dict(eps_mps=eps_mps, max_iterations=max_iterations, release=True, progress=progress,
               sensitivities=True if summary_ahead else None)
    direct = dict(v_ref=start_ref if v_ref is None else v_ref, table_reference=table_reference, **clarabel_settings)
    if v_ref is not None or not continuation or not wants_continuation(grid):
        solver = ScpSolver(grid, vehicle, **direct)
        reference = _reference_ahead(grid, vehicle, solver.v_table, summary_ahead)
        return _with_reference(solver.run(**run), reference)
    try:
        start = coarse_start(vehicle, grid, eps_mps, max_iterations, clarabel_settings, progress)
    except InputError:
        raise
    except SocpError as exc:
        # a coarse grid can be infeasible where the fine one is not (a short interval on
        # too few nodes): solve the requested grid directly
        solver = ScpSolver(grid, vehicle, **direct)
        reference = _reference_ahead(grid, vehicle, solver.v_table, summary_ahead)
        result = _with_reference(solver.run(**run), reference)
        result.notes.append(f"continuation skipped: the coarser grid failed ({exc})")
        return result
    table = initial_reference(grid, vehicle) if table_reference is None else table_reference
    reference = _reference_ahead(grid, vehicle, table, summary_ahead)
    solver = ScpSolver(grid, vehicle, start=start, table_reference=table, **clarabel_settings)
    result = _with_reference(solver.run(**run), reference)
    result.coarse = start.source
    result.solve_time_s += start.source.solve_time_s
    return result


def _reference_ahead(grid, vehicle: Vehicle, v, wanted: bool) -> ReferenceAhead | None:
    """The table's reference driven exactly on a thread from now on, where the summary is wanted."""
    if not wanted:
        return None
    return ReferenceAhead(grid, vehicle, v() if callable(v) else v)


def _with_reference(result: Result, reference: ReferenceAhead | None) -> Result:
    result._reference_ahead = reference
    return result
