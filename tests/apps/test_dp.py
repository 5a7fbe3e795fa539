"""Dynamic-programming reference on the original problem (issue 4): how good is the
convexification?

Measured on tests/data/dp_line.toml at ds = 20 m, battery range +-0.25 kWh
(bench/results/dp_grid_study.txt has the full study): SCP 13.106 MJ; DP (exact split)
13.249 / 13.192 / 13.146 / 13.134 MJ at (speed levels, battery points) = (21, 21) /
(41, 41) / (41, 81) / (81, 81), i.e. +1.09, +0.66, +0.30, +0.21 % above the SCP, moving
toward it as the grid is refined (stretched to the budgets: +0.83, +0.37, +0.24, +0.13 %).
The bounds below carry a factor of about 2 on those figures. At ds = 10 m the DP comes to
+0.06 % at 321 speed levels; it is never below the SCP.
"""

import argparse
import json

import numpy as np
import pytest
from conftest import DATA, TOL

import golden

import socp
from socp.model import Vehicle, load_route, make_grid
from socp.model.physics import distance_mean_speed, em_force_bounds_n, segment_times_s, traction_force_n
from socp.cli import dp as cli_dp
from socp.apps.dp import kernels as K
from socp.apps.dp.solve import _params, charge_penalty, segment_columns, solve_dp, stretch_to_budgets
from socp.core.verify import verify

DS = 20.0
RANGE_J = 0.9e6  # +-0.25 kWh: above the profile's swing (~0.17 kWh), below half the window
GAP_BOUND = 0.6e-2  # DP (41, 81) above SCP by 0.30 % measured


@pytest.fixture(scope="module")
def dp_route():
    return load_route(DATA / "dp_line.toml")


@pytest.fixture(scope="module")
def scp_fuel(dp_route):
    result = socp.solve(dp_route, ds=DS)
    assert result.ok
    return result.summary()["fuel_mj"]


@pytest.fixture(scope="module")
def dp_fine(dp_route):
    return solve_dp(dp_route, ds=DS, n_speed=41, n_battery=81, battery_range_j=RANGE_J)


@pytest.fixture(scope="module")
def dp_coarse(dp_route):
    return solve_dp(dp_route, ds=DS, n_speed=21, n_battery=21, battery_range_j=RANGE_J)


def test_dp_solution_passes_exact_verification(dp_route, dp_fine):
    res = dp_fine
    grid = make_grid(dp_route, DS)
    assert res.verified, res.own_verification.describe()
    # re-check the DP's own split independently of the result object
    check = verify(grid, Vehicle(), res.v_mps, res.f_m_n, res.f_g_n, res.f_b_n, float(res.battery_j[0]))
    assert check.ok, check.describe()
    assert check.fuel_j / 1e6 == pytest.approx(res.fuel_own_split_mj, rel=TOL["round_off"])
    assert np.all(res.interval_times_s <= grid.budget_s)
    assert np.all(res.slack_s < 1.0)  # the multipliers were found: budgets nearly used
    assert np.all(res.v_mps <= grid.v_max_mps + 1e-12) and np.all(res.v_mps[grid.is_stop] == 0)
    assert res.battery_j[0] == pytest.approx(res.battery_j[-1], abs=1e-6)
    assert not res.range_touched and res.battery_swing_j < 2 * RANGE_J
    # the exact re-solved split of the same speed profile can only be better
    assert res.fuel_mj <= res.fuel_own_split_mj + 1e-9


def test_stretched_profile_uses_the_budgets_exactly(dp_route, dp_fine):
    grid = make_grid(dp_route, DS)
    v = stretch_to_budgets(grid, dp_fine.v_mps)
    times = grid.interval_sums(segment_times_s(grid, v))
    assert times == pytest.approx(grid.budget_s, rel=TOL["round_off"])
    assert np.all(v <= dp_fine.v_mps) and np.all(v[~grid.is_stop] > 0)
    assert dp_fine.stretched_verified, dp_fine.stretched.verification.describe()
    assert dp_fine.fuel_stretched_mj == pytest.approx(dp_fine.stretched.verification.fuel_j / 1e6)


def test_dp_and_scp_agree(scp_fuel, dp_fine, dp_coarse):
    gap = (dp_fine.fuel_mj - scp_fuel) / scp_fuel
    assert abs(gap) < GAP_BOUND
    # neither beats the other by more than the DP's grid error explains: the DP may only be
    # below the SCP by what one refinement step changes the DP fuel
    grid_error = abs(dp_coarse.fuel_mj - dp_fine.fuel_mj)
    assert dp_fine.fuel_mj >= scp_fuel - grid_error
    assert dp_fine.fuel_own_split_mj >= scp_fuel - grid_error
    assert dp_fine.fuel_stretched_mj >= scp_fuel - grid_error
    assert abs(dp_fine.fuel_stretched_mj - scp_fuel) < GAP_BOUND * scp_fuel
    # the SCP profile is no better than what the DP's own multipliers price it at: the
    # first-order cost of the DP's unused time is smaller than the gap it would have to explain
    assert dp_fine.slack_fuel_mj < 0.5 * GAP_BOUND * scp_fuel


def test_refined_dp_grid_moves_toward_scp(scp_fuel, dp_fine, dp_coarse):
    assert dp_coarse.verified and dp_fine.verified
    assert dp_fine.fuel_mj < dp_coarse.fuel_mj
    assert abs(dp_fine.fuel_mj - scp_fuel) < abs(dp_coarse.fuel_mj - scp_fuel)
    assert dp_coarse.fuel_mj - scp_fuel < 2.2e-2 * scp_fuel  # +1.09 % measured


def test_segment_kernel_matches_the_exact_model(dp_route):
    """kernels.segment against model.physics and the fixed-speed problem's EM bounds."""
    veh = Vehicle()
    grid = make_grid(dp_route, DS)
    p = _params(veh)
    rng = np.random.default_rng(4)
    v = rng.uniform(0.0, 1.0, grid.n_nodes) * grid.v_max_mps
    froad = segment_columns(grid, veh)
    f_t = traction_force_n(veh, grid, v * v)
    lo, hi = em_force_bounds_n(veh, grid, v)
    dt, vbar = segment_times_s(grid, v), distance_mean_speed(v)
    n_ok = 0
    for k in range(grid.n_segments):
        ok, fm, y, c, vb, t, fb_lo, fb_hi, r1 = K.segment(v[k], v[k + 1], grid.ds_m[k], froad[k], p)
        decel = (v[k] ** 2 - v[k + 1] ** 2) / (2 * grid.ds_m[k])
        drivable_em = f_t[k] <= hi[k] and decel <= veh.decel_max_mps2
        if not drivable_em:
            assert not ok
            continue
        if not ok:
            continue  # EGU + battery cannot supply it: checked below on the accepted ones
        n_ok += 1
        assert fm == pytest.approx(max(f_t[k], lo[k]), rel=TOL["round_off"], abs=1e-9)
        assert y == pytest.approx(max(veh.em_efficiency * fm, fm / veh.em_efficiency), rel=TOL["round_off"])
        assert t == pytest.approx(dt[k], rel=TOL["round_off"]) and vb == pytest.approx(vbar[k], rel=TOL["round_off"])
        vf = max(v[k], v[k + 1])
        assert c == pytest.approx(veh.battery_resistance_ohm * vf / veh.battery_voltage_v**2, rel=TOL["round_off"])
        # every F_B in the range is feasible at the true speed, both ends inclusive
        for fb in (fb_lo, fb_hi):
            fg = K.egu_force(fb, y, c)
            assert veh.battery_power_min_w - 1e-6 <= fb * vf <= veh.battery_power_max_w + 1e-6
            assert 0 <= fg * vf <= veh.egu_power_max_w * (1 + 1e-12)
            assert fg + fb >= y + c * fb * fb - 1e-9
        if np.isfinite(r1) and fb_lo <= r1 <= fb_hi:
            assert K.egu_force(r1, y, c) == pytest.approx(0.0, abs=1e-6)
    assert n_ok > grid.n_segments // 3


def test_battery_force_is_optimised_exactly_against_the_interpolated_value():
    """inner() against a brute-force minimisation over a fine F_B grid."""
    veh = Vehicle()
    p = _params(veh)
    rng = np.random.default_rng(7)
    ne, dd = 41, 20e3
    d0 = -dd * (ne - 1) / 2
    deltas = d0 + dd * np.arange(ne)
    for trial in range(30):
        v0, v1 = rng.uniform(2.0, 14.0, 2)
        ok, fm, y, c, vbar, dt, lo, hi, r1 = K.segment(v0, v1, 10.0, np.array([1030.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), p)
        if not ok:
            continue
        # a value row: convex (fuel-equivalent slope and curvature) or with a kink and +inf
        vrow = 2.5 * np.maximum(0.0, -deltas) - 2.2 * deltas + 3e-7 * deltas**2
        if trial % 3 == 0:
            vrow = vrow + rng.uniform(0, 2e3, ne)  # not convex
        if trial % 4 == 1:
            vrow[: ne // 3] = np.inf
        da = rng.uniform(d0 + 0.2 * (ne * dd), d0 + 0.8 * (ne * dd))
        cost, fb = K.inner(da, vrow, ne, d0, dd, 10.0, y, c, vbar, lo, hi, r1, veh.fuel_a1, veh.fuel_a2_per_w)
        fbs = np.linspace(lo, hi, 200001)
        x = da - 10.0 * fbs
        vi = np.interp(x, deltas, np.where(np.isfinite(vrow), vrow, 1e30))
        inside = (x >= d0) & (x <= deltas[-1])
        # interpolation next to +inf is +inf
        idx = np.clip(np.searchsorted(deltas, x, side="right") - 1, 0, ne - 2)
        fin = np.isfinite(vrow[idx]) & np.isfinite(vrow[idx + 1])
        g = np.maximum(0.0, y + c * fbs**2 - fbs)
        total = 10.0 * (veh.fuel_a1 * g + veh.fuel_a2_per_w * vbar * g**2) + vi
        total[~(inside & fin)] = np.inf
        brute = float(np.min(total))
        if not np.isfinite(brute):
            assert not np.isfinite(cost)
            continue
        # inner is exact, the brute force sits on a grid of F_B: it can miss a kink by one
        # step at the steepest slope (fuel and value both < 20 J per N and metre)
        tol = 20.0 * 10.0 * (fbs[1] - fbs[0])
        assert cost <= brute + 1e-9 * abs(brute)
        assert cost >= brute - tol
        assert lo - 1e-9 <= fb <= hi + 1e-9


def test_charge_penalty_exceeds_the_cost_of_charging():
    veh = Vehicle()
    p = _params(veh)
    worst = 0.0
    for v in np.linspace(1.0, 20.0, 40):
        ok, fm, y, c, vbar, dt, lo, hi, r1 = K.segment(v, v, 10.0, np.array([1030.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), p)
        assert ok
        # marginal fuel per joule stored when charging at the strongest allowed rate
        f = lo + 1e-3
        g = y + c * f * f - f
        marginal = (veh.fuel_a1 + 2 * veh.fuel_a2_per_w * vbar * g) * (1 - 2 * c * f)
        worst = max(worst, marginal)
    assert charge_penalty(veh) > worst


def test_validate_dp_cli_json(capsys):
    parser = argparse.ArgumentParser(prog="socp")
    sub = parser.add_subparsers(dest="command")
    cli_dp.add_parser(sub)
    args = parser.parse_args(["validate-dp", str(DATA / "dp_line.toml"), "--ds", "20", "--json",
                              "--n-speed", "21", "--n-battery", "21"])
    code = cli_dp.run(args)
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["ok"]
    assert out["dp"]["n_speed"] == 21 and out["dp"]["n_battery"] == 21 and out["nodes"] == 61
    gap = 100 * (out["dp"]["fuel_mj"] - out["scp"]["fuel_mj"]) / out["scp"]["fuel_mj"]
    assert out["gap_percent"] == pytest.approx(gap)
    assert 0 < out["gap_percent"] < 4.0
    assert out["run_time_ratio_dp_over_scp"] == pytest.approx(out["dp"]["run_time_s"] / out["scp"]["run_time_s"])


def test_validate_dp_cli_default_route_text(capsys):
    parser = argparse.ArgumentParser(prog="socp")
    sub = parser.add_subparsers(dest="command")
    cli_dp.add_parser(sub)
    args = parser.parse_args(["validate-dp", "--ds", "20", "--n-speed", "21", "--n-battery", "21"])
    assert cli_dp.run(args) == 0
    text = capsys.readouterr().out
    assert "DP validation line" in text and "gap DP - SCP" in text and "run time DP / SCP" in text


def test_bad_battery_grid_is_rejected(dp_route):
    with pytest.raises(ValueError, match="odd"):
        solve_dp(dp_route, ds=DS, n_speed=11, n_battery=20)


@pytest.fixture(scope="module")
def scp_fuel_10(dp_route):
    result = socp.solve(dp_route, ds=10.0)
    assert result.ok
    return result.summary()["fuel_mj"]


@pytest.fixture(scope="module")
def dp_default_10(dp_route):
    return solve_dp(dp_route, ds=10.0)


def test_dp_line_golden_figures(dp_route, dp_default_10):
    result = socp.solve(dp_route, ds=10.0)
    got = {"scp_fuel_mj": result.summary()["fuel_mj"], "scp_iterations": result.iterations,
           "dp_fuel_mj": dp_default_10.fuel_mj, "dp_own_split_fuel_mj": dp_default_10.fuel_own_split_mj,
           "dp_stretched_fuel_mj": dp_default_10.fuel_stretched_mj}
    assert golden.check(got, golden.DP_LINE_10M) == []


def test_default_grid_agrees_with_scp(scp_fuel_10, dp_default_10):
    """ds = 10 m (the default of both), the DP's default grid (81 x 81, +-0.5 kWh): measured
    gap +0.48 % (+0.28 % stretched to the budgets), about 10 s."""
    res = dp_default_10
    assert res.verified and res.stretched_verified and not res.range_touched
    gap = (res.fuel_mj - scp_fuel_10) / scp_fuel_10
    assert 0.0 < gap < 1.0e-2
    assert 0.0 < (res.fuel_stretched_mj - scp_fuel_10) / scp_fuel_10 < 0.6e-2


@pytest.mark.slow
def test_finer_speed_grid_closes_the_gap(dp_route, scp_fuel_10, dp_default_10):
    """161 speed levels at ds = 10 m: measured gap +0.19 % (from +0.48 % at 81), ~1 min."""
    res = solve_dp(dp_route, ds=10.0, n_speed=161)
    assert res.verified
    assert res.fuel_mj < dp_default_10.fuel_mj
    assert -0.1e-2 < (res.fuel_mj - scp_fuel_10) / scp_fuel_10 < 0.4e-2


def test_validate_dp_bad_grid_is_one_line_error(capsys):
    from socp.cli import main

    code = main(["validate-dp", "--n-battery", "20"])
    err = capsys.readouterr().err
    assert code == 1 and "--n-battery must be odd" in err and len(err.strip().splitlines()) == 1
