"""The exact re-drive's polish (socp/core/polish.py): Newton on the active set, qdldl KKT
solves, accepted only by its optimality check, otherwise Clarabel as before."""

import numpy as np
import pytest
import scipy.sparse as sp
from conftest import DATA, TOL, rel

import socp
import socp.core.evaluate as evaluate
from socp.assemble import ConicProblem, build_fixed_speed_problem
from socp.core.conic import ConicSolver
from socp.core.polish import check, polish
from socp.model import load_route

def ev_layout(result):
    return build_fixed_speed_problem(result.grid, result.vehicle, result.optimum.v_mps).layout


POWERTRAINS = ("series-hybrid", "battery-electric", "fuel-cell", "plug-in-series")


def _cone_problem() -> ConicProblem:
    """min t  s.t.  x1 = 1, x2 >= 2, |(x1, x2)| <= t: the optimum is t = sqrt(5), and the
    cone binds (a nonlinear equality), the bound too, the equality's dual is -1/sqrt(5)."""
    A = sp.csc_matrix(np.array([[0, 1.0, 0], [0, 0, -1.0], [-1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]]))
    return ConicProblem(P=sp.csc_matrix((3, 3)), q=np.array([1.0, 0, 0]), A=A, b=np.array([1.0, -2.0, 0, 0, 0]),
                        n_zero=1, n_nonneg=1, n_soc=1, layout=None, constant_kj=0.0)


def test_polish_solves_a_cone_problem_with_a_known_optimum():
    out = polish(_cone_problem(), np.array([2.5, 1.1, 2.3]))
    assert out.ok, out.reason
    assert out.x == pytest.approx([np.sqrt(5.0), 1.0, 2.0], abs=1e-12)
    # Clarabel's dual: stationarity 1 + A'z = 0 on t, z of the cone = lambda J s
    assert out.z[0] == pytest.approx(-1.0 / np.sqrt(5.0), abs=1e-12)
    assert out.z[1] == pytest.approx(2.0 / np.sqrt(5.0), abs=1e-12)


def test_check_fails_off_the_optimum():
    problem = _cone_problem()
    out = polish(problem, np.array([2.5, 1.1, 2.3]))
    assert check(problem, out.x, out.z)["ok"]
    nudged = out.x + np.array([0.0, 0.0, 1e-6])  # the bound no longer binds: complementarity
    assert not check(problem, nudged, out.z)["ok"]
    assert check(problem, nudged, out.z)["gap"] > 1e-9
    flipped = out.z.copy()
    flipped[1] = -flipped[1]  # a wrong-signed multiplier: dual infeasible
    assert check(problem, out.x, flipped)["dual"] > 1e-9
    outside = out.x - np.array([1e-6, 0.0, 0.0])  # t below the norm: outside the cone
    assert check(problem, outside, out.z)["primal"] > 1e-9


def test_wrong_active_set_is_not_accepted():
    problem = _cone_problem()
    binding = np.array([True, False, False, False, False])  # the bound and the cone left free
    out = polish(problem, np.array([2.5, 1.1, 2.3]), binding, max_rounds=1)
    assert not out.ok and out.reason


@pytest.fixture(scope="module")
def short_runs():
    """Each powertrain on the short line: today's re-drive (Clarabel) and the polished one."""
    route = load_route(DATA / "short_line.toml")
    out = {}
    for name in POWERTRAINS:
        veh = socp.vehicle(powertrain=name)
        plain = socp.solve(route, veh, ds=10.0)
        evaluate.POLISH = True
        try:
            polished = socp.solve(route, veh, ds=10.0)
        finally:
            evaluate.POLISH = False
        out[name] = plain, polished
    return out


@pytest.mark.parametrize("name", POWERTRAINS)
def test_polished_or_fallen_back_equals_todays_redrive(short_runs, name):
    plain, polished = short_runs[name]
    assert plain.status == polished.status == "optimal"
    a, b = plain.summary(), polished.summary()
    key = "fuel_mj" if name != "battery-electric" else "energy_kwh_per_km"
    assert rel(b[key], a[key]) <= TOL["physics_residual"]  # 1e-9: the same optimum
    if polished.optimum.polish == "accepted":
        assert polished.optimum.clarabel_time_s == 0.0  # no interior-point solve
        # the split is the one Clarabel approaches as its tolerance tightens (its default 1e-8
        # leaves the generator force 1.8e-6 off, 1e-10 4e-7, measured on this line)
        ev = polished.optimum
        tight = ConicSolver(build_fixed_speed_problem(polished.grid, polished.vehicle, ev.v_mps),
                            **{k: 1e-10 for k in ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_ktratio")}).solve()
        f_g = tight.x[ev_layout(polished).FG] * 1e3
        assert np.max(np.abs(ev.f_g_n - f_g)) <= 1e-6 * np.max(np.abs(f_g))
    else:
        assert polished.optimum.polish.startswith("fell back: ")
        assert any("the polish fell back" in n for n in polished.notes)
        assert b[key] == a[key]  # the same Clarabel solve


def test_the_polish_is_accepted_somewhere(short_runs):
    """Not every fallback: the short line's hybrid is polished (measured: 9e-12 from Clarabel)."""
    assert short_runs["series-hybrid"][1].optimum.polish == "accepted"


def test_forced_fallback_is_todays_redrive(short_runs, monkeypatch):
    """A first guess that binds nothing but the dynamics: the polish cannot be accepted, and
    the re-drive is Clarabel's, exactly as without the polish."""
    plain, _ = short_runs["series-hybrid"]
    import socp.core.polish as polish_module

    def nothing_binds(problem, x, tight_cones=False):
        out = np.zeros(problem.m, bool)
        out[:problem.n_zero] = True
        return out

    monkeypatch.setattr(evaluate, "first_guess", nothing_binds)
    monkeypatch.setattr(polish_module, "MAX_ROUNDS", 1)
    monkeypatch.setattr(evaluate, "POLISH", True)
    forced = socp.solve(load_route(DATA / "short_line.toml"), socp.vehicle(powertrain="series-hybrid"), ds=10.0)
    assert forced.optimum.polish.startswith("fell back: ")
    assert forced.summary()["fuel_mj"] == plain.summary()["fuel_mj"]
    assert forced.ok
