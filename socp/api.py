"""The one-call API."""

from __future__ import annotations

import numpy as np

from model import Route, Vehicle, make_grid

from .result import Result
from .scp import DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS, ScpSolver

DEFAULT_DS_M = 10.0


def solve(route: Route, vehicle: Vehicle | None = None, ds: float = DEFAULT_DS_M, *,
          v_ref: np.ndarray | None = None, eps_mps: float = DEFAULT_EPS_MPS,
          max_iterations: int = DEFAULT_MAX_ITERATIONS, **clarabel_settings) -> Result:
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
        SCP stopping rule, eq. (25), and iteration limit.

    Returns
    -------
    Result
        ``result.ok`` is True only when SCP converged and the exact re-check passed.
    """
    grid = make_grid(route, ds)
    solver = ScpSolver(grid, vehicle or Vehicle(), v_ref=v_ref, **clarabel_settings)
    return solver.run(eps_mps=eps_mps, max_iterations=max_iterations)
