"""The objective reaches Clarabel times ``conic.OBJECTIVE_SCALE``: what a solve returns is
in the problem's own units (x, the duals, the objective), and it is the same optimum."""

import numpy as np
from conftest import rel

from socp.assemble import build_scp_problem
from socp.core import conic
from socp.core.conic import FAST_SETTINGS, ConicSolver
from socp.core.reference import initial_reference
from socp.model import Vehicle


def _stationarity(problem, x, z) -> float:
    """|P x + q + A' z| relative to the largest term: zero at a KKT point of ``problem``."""
    P = problem.P + problem.P.T - np.diag(problem.P.diagonal())  # P is stored upper triangular
    terms = [P @ x, problem.q, problem.A.T @ z]
    return float(np.max(np.abs(sum(terms))) / max(np.max(np.abs(t)) for t in terms))


def test_a_scaled_objective_returns_the_problems_own_units(short_grid, monkeypatch):
    problem = build_scp_problem(short_grid, Vehicle(), initial_reference(short_grid, Vehicle()))
    f = conic.OBJECTIVE_SCALE
    assert f != 1.0 and problem.P.nnz and np.any(problem.q)
    scaled = ConicSolver(problem, **FAST_SETTINGS).solve()
    monkeypatch.setattr(conic, "OBJECTIVE_SCALE", 1.0)
    plain = ConicSolver(problem, **FAST_SETTINGS).solve()
    assert scaled.solved and plain.solved
    # the duals are those of the problem as assembled: its KKT conditions hold with them
    assert _stationarity(problem, scaled.x, scaled.z) < 1e-6
    assert _stationarity(problem, scaled.x, scaled.z * f) > 1e-2 or np.allclose(scaled.z, 0)
    assert rel(scaled.objective, plain.objective) < 1e-8 and scaled.gap < 1e-6 * abs(scaled.objective)
    speeds = [problem.layout.speeds_mps(s.x) for s in (scaled, plain)]
    assert np.max(np.abs(speeds[0] - speeds[1])) < 1e-5
    big = np.abs(plain.z) > 1e-3 * np.max(np.abs(plain.z))  # the duals of the rows that bind
    assert np.max(np.abs(scaled.z[big] - plain.z[big]) / np.abs(plain.z[big])) < 1e-3
