"""Waits on a timetable: the battery pays for the true wait (issue 25).

On a timetable the bus waits at each stop for what the interval before leaves of its
budget, and the battery alone feeds the auxiliary load meanwhile. Counted on the dt
columns (which bound the true time from above), a slack time cone shortened that wait on
paper where the battery window binds during it: ``hybrid_signal_not_converged`` without
its signal, on its timetable, at ds 5 m, ended 13.5 kJ below the battery floor (and off its
charge balance) in the exact re-check, the last segment's dt 0.52 s above its true time.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import socp
from socp.model import make_grid

from conftest import TOL

DATA = Path(__file__).resolve().parents[1] / "data" / "hybrid_signal_not_converged"


def _timetabled():
    route = socp.load_route(DATA / "route.toml")
    return dataclasses.replace(route, signals=None, timetable=True), socp.load_vehicle(DATA / "vehicle.toml")


def test_the_battery_pays_for_the_true_wait_where_its_window_binds():
    """The reproducer's route on its timetable: the exact re-check (its own standing drain
    from the exact times) passes, the battery window and the charge balance included, and
    the SCP says where it found the time cones slack."""
    route, veh = _timetabled()
    res = socp.solve(route, veh, ds=5.0)
    ver = res.optimum.verification
    assert res.optimum.drivable and ver is not None
    assert ver.ok, ver.describe()
    assert any("time cones were slack before the wait at 2718.5 m" in n for n in res.notes)
    # the last stop's wait drains the whole window: the bus arrives with a full pack and
    # leaves with an empty one (a wait shortened on paper would leave it below the floor)
    tol = next(c for c in ver.checks if c.name == "battery energy min").tolerance
    assert ver.battery_j[-1] == pytest.approx(veh.battery_energy_max_j, abs=tol)
    assert ver.battery_end_j == pytest.approx(veh.battery_energy_min_j, abs=tol)
    assert res.status == "optimal"  # the tangents switched on from a tight solve converge (eq. (25))


def test_without_the_tangents_the_exact_re_check_sees_the_wait_shortened_on_paper(monkeypatch):
    """The same solve with the switch to tangents disabled: the exact re-check rejects it
    (the test above can fail), the battery below its floor after the last wait."""
    from socp.core import scp

    monkeypatch.setattr(scp, "WAIT_SLACK_S", np.inf)
    route, veh = _timetabled()
    ver = socp.solve(route, veh, ds=5.0).optimum.verification
    assert ver is not None and not ver.ok
    assert "battery energy min" in {c.name for c in ver.failed()}


def test_the_waits_tangent_bounds_the_true_time_from_below_and_is_exact_at_the_reference():
    """The row defining a tangent wait's driving time: at most the exact time of the
    interval before at any speeds, equal to it at the reference; numba and numpy agree."""
    from socp.assemble import build_scp_problem
    from socp.assemble.kernels import update_numba, update_numpy

    route, veh = _timetabled()
    grid = make_grid(route, 10.0)
    rng = np.random.default_rng(25)
    stops = np.ones(grid.stop_nodes.size, dtype=bool)
    checked = 0
    for trial in range(4):
        v_ref = rng.uniform(0.2 if trial else 0.5, 8.0, grid.n_nodes)
        v_ref[grid.is_stop] = 0.0
        prob = build_scp_problem(grid, veh, v_ref, tangent_waits=stops)
        spec, lay = prob.update.wait, prob.layout
        assert spec is not None and spec.row.size == grid.n_intervals
        a_np, b_np, p_np = prob.A.data.copy(), prob.b.copy(), prob.P.data.copy()
        update_numpy(prob.update, v_ref, a_np, b_np, p_np)
        a_nb, b_nb, p_nb = prob.A.data.copy(), prob.b.copy(), prob.P.data.copy()
        update_numba(prob.update, v_ref, a_nb, b_nb, p_nb)
        assert np.allclose(a_np, a_nb, rtol=TOL["kernel_twin"], atol=0) and np.allclose(b_np, b_nb, rtol=TOL["kernel_twin"])
        A = prob.A.tocsr()
        for k, v in enumerate([v_ref] + [rng.uniform(0.2, 8.0, grid.n_nodes) for _ in range(10)]):
            v = v.copy()
            v[grid.is_stop] = 0.0
            x = np.zeros(prob.n)
            x[lay.z] = v[lay.free_nodes] ** 2
            true = grid.interval_sums(2 * grid.ds_m / (v[:-1] + v[1:]))
            for q, row in enumerate(spec.row):
                # zero cone: tau + (entries on z) = b, so tau at this point is b - A_z x
                tau = prob.b[row] - A[row] @ x
                assert tau <= true[q] * (1 + 1e-12)
                if k == 0 and np.all(v_ref[~grid.is_stop] >= 0.1):  # exact where no floor bites
                    assert tau == pytest.approx(true[q], rel=1e-10)
                    checked += 1
    assert checked >= 2


def test_same_convex_problem_as_the_cvxpy_peer_with_tangent_waits():
    """One convex problem with every wait on tangents: the hand assembly and the CVXPY peer
    (its own writing of the tangent) agree; the waits are 2.3 MJ and 3.6 MJ of battery
    energy, far above the tolerance, so a wait left out on either side would be seen."""
    cvxpy_model = pytest.importorskip("peer_cvxpy")
    from socp.assemble import build_scp_problem
    from socp.core.conic import ConicSolver
    from socp.core.reference import initial_reference

    route, veh = _timetabled()
    grid = make_grid(route, 10.0)
    v_ref = initial_reference(grid, veh)
    stops = np.ones(grid.stop_nodes.size, dtype=bool)
    ours = ConicSolver(build_scp_problem(grid, veh, v_ref, tangent_waits=stops)).solve()
    assert ours.solved
    theirs, _ = cvxpy_model.solve(grid, veh, v_ref, tangent_waits=stops)
    assert abs(ours.objective - theirs) / abs(theirs) < TOL["fuel_vs_cvxpy"]


def test_a_wait_shortened_on_paper_matters_where_the_hidden_energy_reaches_the_floor():
    """``StopEnergy.shortened_matters`` against the exact re-check's own battery levels: a
    battery-electric bus (end free above a floor) on a timetable, the first wait given a
    slack hiding half, then twice, the smallest margin the exact levels keep above the floor
    after it; a charge-sustaining closure (an equality) always matters."""
    from socp.core.scp import ScpSolver

    route = dataclasses.replace(socp.load_route(Path(__file__).resolve().parents[1] / "data" / "short_line.toml"),
                                timetable=True)
    veh = socp.vehicle(powertrain="battery-electric").replace(auxiliary_power_w=5e3)
    grid = make_grid(route, 10.0)
    solver = ScpSolver(grid, veh)
    res = solver.run()
    assert res.ok
    x, energy = res.dual_point.x, solver.layout.stop_energy
    assert not energy.cyclic and energy.events.standing_power_w > 0
    ver = res.optimum.verification
    stop = int(energy.events.waiting[0])
    after = ver.battery_j[grid.stop_nodes[stop] + 1:]
    margin = min(float(np.min(after)) - veh.battery_energy_min_j,
                 ver.battery_end_j - max(veh.battery_end_min_j, veh.battery_energy_min_j))
    assert margin > 0
    floors = (grid.stop_nodes, veh.battery_energy_min_j, max(veh.battery_end_min_j, veh.battery_energy_min_j))
    for share, matters in ((0.5, False), (2.0, True)):
        slack = np.zeros(grid.stop_nodes.size)
        slack[stop] = share * margin / energy.events.standing_power_w
        assert energy.shortened_matters(x, solver.layout, slack, *floors)[stop] == matters
        cyclic = dataclasses.replace(energy, cyclic=True)
        assert cyclic.shortened_matters(x, solver.layout, slack, *floors)[stop]
