"""Routes with traffic signals in sweeps and sizing: each case chooses its windows
(``search.solve_with_signals``), or reuses those of the last case solved on the same route
(its neighbour) when they still solve for this vehicle."""

from __future__ import annotations

from ...core.api import solve_route
from ...core.result import Result
from ...model import Vehicle
from .search import solve_with_signals


def solve_signal_case(entry, vehicle: Vehicle, ds: float, *, eps_mps: float, max_iterations: int) -> Result:
    """Solve one case on ``entry``'s route (a sweep worker's prepared route, whose ``plan``
    holds the last working choice of windows on it, or None)."""
    def solve(route, v_ref):
        return solve_route(route, vehicle, ds, v_ref=v_ref, eps_mps=eps_mps, max_iterations=max_iterations)

    result = solve_with_signals(entry.grid.route, vehicle, ds, solve, reuse=entry.plan)
    if result.ok:
        entry.plan = result.grid.route.signal_plan
    return result


__all__ = ["solve_signal_case"]
