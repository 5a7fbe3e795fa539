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
from socp.assemble.fixed_speed import warm_point
from socp.core.polish import check, first_guess, polish
from socp.model import load_route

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
    """Each powertrain on the short line: today's re-drive (Clarabel), the polished one, and
    the re-drive's input (grid, vehicle, speeds, the SCP's split)."""
    import socp.core.scp as scp

    route = load_route(DATA / "short_line.toml")
    inner, seen = scp.evaluate_profile, []

    def spy(grid, vehicle, v, fallback=None, **kw):
        seen.append((grid, vehicle, np.array(v), fallback))
        return inner(grid, vehicle, v, fallback=fallback, **kw)

    out = {}
    for name in POWERTRAINS:
        veh = socp.vehicle(powertrain=name)
        scp.evaluate_profile = spy
        try:
            plain = socp.solve(route, veh, ds=10.0)
        finally:
            scp.evaluate_profile = inner
        evaluate.POLISH = True
        try:
            polished = socp.solve(route, veh, ds=10.0)
        finally:
            evaluate.POLISH = False
        out[name] = plain, polished, seen[-1]
    return out


def _objective(problem, x):
    return 0.5 * x @ (problem.P @ x) + problem.q @ x + problem.constant_kj


@pytest.mark.parametrize("name", POWERTRAINS)
def test_polished_or_fallen_back_equals_todays_redrive(short_runs, name):
    plain, polished, _ = short_runs[name]
    assert plain.status == polished.status == "optimal"
    a, b = plain.summary(), polished.summary()
    key = "fuel_mj" if name != "battery-electric" else "energy_kwh_per_km"
    if polished.optimum.polish == "accepted":
        assert polished.optimum.clarabel_time_s == 0.0  # no interior-point solve
        # today's re-drive stops at Clarabel's 1e-8: it is that far from the exact optimum
        # (measured 9e-12 on the hybrid, 2.5e-9 on the battery bus); the optimum itself is
        # held to 1e-9 below, against Clarabel at 1e-10
        assert rel(b[key], a[key]) <= 1e-8
    else:
        assert polished.optimum.polish.startswith("fell back: ")
        assert any("the polish fell back" in n for n in polished.notes)
        assert b[key] == a[key]  # the same Clarabel solve


@pytest.mark.parametrize("name", POWERTRAINS)
def test_polish_is_the_optimum_clarabel_approaches(short_runs, name):
    """Where the polish is accepted, its objective is Clarabel's at 1e-10 to 1e-9 and its split
    closer to that than Clarabel's default 1e-8 is (at 1e-12 Clarabel stops AlmostSolved on the
    hybrid, 2e-8 off)."""
    grid, vehicle, v, split = short_runs[name][2]
    problem = build_fixed_speed_problem(grid, vehicle, v, coasting=True)
    x0 = warm_point(problem, vehicle, *split[:4])
    out = polish(problem, x0, first_guess(problem, x0, tight_cones=True), cones_bind=True)
    if not out.ok:
        pytest.skip(f"not polished here: {out.reason[:80]}")
    tight = ConicSolver(problem, **{k: 1e-10 for k in ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_ktratio")}).solve()
    loose = ConicSolver(problem).solve()
    assert tight.status_name == "Solved"
    assert rel(_objective(problem, out.x), tight.objective) <= TOL["physics_residual"]
    lay = problem.layout
    f_tight = np.concatenate(lay.forces_n(tight.x))
    near = np.max(np.abs(np.concatenate(lay.forces_n(out.x)) - f_tight))
    assert near <= np.max(np.abs(np.concatenate(lay.forces_n(loose.x)) - f_tight))


def test_the_polish_is_accepted_somewhere(short_runs):
    """Not every fallback: the short line's hybrid is polished (measured: 9e-12 from Clarabel)."""
    assert short_runs["series-hybrid"][1].optimum.polish == "accepted"


def test_forced_fallback_is_todays_redrive(short_runs, monkeypatch):
    """A first guess that binds nothing but the dynamics: the polish cannot be accepted, and
    the re-drive is Clarabel's, exactly as without the polish."""
    plain = short_runs["series-hybrid"][0]
    def nothing_binds(problem, x, tight_cones=False):
        out = np.zeros(problem.m, bool)
        out[:problem.n_zero] = True
        return out

    monkeypatch.setattr(evaluate, "first_guess", nothing_binds)
    monkeypatch.setattr(evaluate, "POLISH", True)
    forced = socp.solve(load_route(DATA / "short_line.toml"), socp.vehicle(powertrain="series-hybrid"), ds=10.0)
    assert forced.optimum.polish.startswith("fell back: ")
    assert forced.summary()["fuel_mj"] == plain.summary()["fuel_mj"]
    assert forced.ok
