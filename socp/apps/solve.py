"""``socp.solve``: one route filtered, its traffic signals' windows chosen first where it
has signals (``apps/signals/``, a search over solves of ``core.api.solve_route``)."""

from __future__ import annotations

import numpy as np

from ..core.api import solve_route
from ..defaults import DEFAULT_DS_M
from ..core.result import Result
from ..model import Route, Vehicle
from .signals.search import solve_with_signals


def solve(route: Route, vehicle: Vehicle | None = None, ds: float = DEFAULT_DS_M, *,
          v_ref: np.ndarray | None = None, progress=None, **options) -> Result:
    """Filter ``route`` for ``vehicle`` (default: the series-hybrid city bus): the optimal
    profile the vehicle follows exactly. The arguments are those of
    :func:`socp.core.api.solve_route` (``eps_mps``, ``max_iterations``, ``continuation``,
    Clarabel settings). A route with traffic signals is solved with each signal passed on
    green (or halted at, until green): ``result.signal_report`` says how."""
    vehicle = vehicle or Vehicle()
    if route.signals is not None and route.signal_plan is None:
        options.pop("summary_ahead", None)  # not for every candidate plan of the search
        return solve_with_signals(
            route, vehicle, ds,
            lambda r, v: solve_route(r, vehicle, ds, v_ref=v_ref if v is None else v, progress=progress, **options),
            progress=progress)
    return solve_route(route, vehicle, ds, v_ref=v_ref, progress=progress, **options)


__all__ = ["DEFAULT_DS_M", "solve"]
