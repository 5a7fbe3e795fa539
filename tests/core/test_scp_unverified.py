"""eq. (25) met but the exact re-check refuses the optimum by a hair (a limit binding where
the battery loss is still linearised at a reference up to eps away): the SCP goes on from that
optimum instead of reporting it not verified (ScpSolver.run)."""

import dataclasses

import pytest
from conftest import DATA

import socp
from socp.core import scp
from socp.core.scp import ScpSolver
from socp.model import load_route, make_grid


@pytest.mark.parametrize("release", [False, True])
def test_a_refused_optimum_is_solved_on_from(monkeypatch, release):
    plain = socp.solve(load_route(DATA / "short_line.toml"))
    real = scp.evaluate_profile
    calls = []

    def refuse_first(grid, vehicle, v, **kwargs):  # the first re-drive refused, as by a hair
        out = real(grid, vehicle, v, **kwargs)
        calls.append(out.verified)
        if len(calls) == 1:
            return dataclasses.replace(out, drivable=False, reason="battery power limit: a stand-in refusal")
        return out

    monkeypatch.setattr(scp, "evaluate_profile", refuse_first)
    grid = make_grid(load_route(DATA / "short_line.toml"), 10.0)
    result = ScpSolver(grid, socp.Vehicle()).run(release=release)
    assert len(calls) == 2 and result.ok and result.status == "optimal"
    assert any("the exact re-check refused the optimum (battery power limit: a stand-in refusal)" in n
               for n in result.notes)
    assert [h.iteration for h in result.history] == list(range(1, len(result.history) + 1))
    assert result.history[-1].delta_mps <= result.eps_mps
    assert abs(result.summary(reference=False)["fuel_mj"] - plain.summary(reference=False)["fuel_mj"]) < 1e-4 * abs(
        plain.summary(reference=False)["fuel_mj"])


def test_no_iteration_left_reports_it_not_verified(monkeypatch):
    real = scp.evaluate_profile
    monkeypatch.setattr(scp, "evaluate_profile", lambda *a, **k: dataclasses.replace(
        real(*a, **k), drivable=False, reason="a stand-in refusal"))
    grid = make_grid(load_route(DATA / "short_line.toml"), 10.0)
    result = ScpSolver(grid, socp.Vehicle()).run(max_iterations=30)
    assert result.status == "not verified" and not result.ok  # refused again after going on: said, not hidden
    assert sum("the exact re-check refused the optimum" in n for n in result.notes) == 1
