"""A campaign of our own (issue 25, item 6): random routes and buses of all four powertrains,
with payload, auxiliary load, grades, speed-limit staircases and traffic signals, each
result checked by an INDEPENDENT recomputation from the route itself (nothing of the code
under test but the result's own profile and forces): the EM torque and power at every node
and breakpoint from the route's own grade there with the payload on board, the brakes, the
battery and generator power at both nodes of each segment, the power balance with the
exact battery loss and the auxiliary load's share, the speed limit at every node and
breakpoint, the stops, the budgets and each signal's passing time against its green windows.

A verified result that this recomputation rejects fails the example (hypothesis shrinks it).
Beyond that, the share of examples that end converged and verified is held to a bar set
below what was measured (docstring of ``_SHARE_BAR``); a refusal must be one of the
package's own errors with a message.

Default run: a few examples; ``-m slow``: hundreds (``SOCP_CAMPAIGN_EXAMPLES`` overrides both),
seeded (``SOCP_CAMPAIGN_HYPOTHESIS=1``: drawn by hypothesis, which shrinks a failure).
"""

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from picks import seeded_cases, strategy

from conftest import TOL

import socp
from socp.core.road_time import road_minimum_times_s
from socp.model import InputError, route_from_mapping
from socp.errors import SocpError

POWERTRAINS = ("series-hybrid", "fuel-cell", "plug-in-series", "battery-electric")
# (of all examples, of those solved) converged and verified. Measured 2026-12-18: default, the
# 6 seeded examples (the same whatever is installed): 6 of 6 (with hypothesis's derandomized
# draws, which move between its releases, 0.833: one signal window the timetable cannot
# reach, a true refusal; the bar allows one such); -m slow, 200 seeded examples (1 min;
# seeded since 2026-12-18: hypothesis's derandomized draws moved not only between its releases
# (0.975 of all with 6.175, 0.965 with 6.177) but with the tests run before in the process:
# after tests/apps/test_signal_windows.py they were other cases from the third on, 0.90 of
# all, so the whole -m slow run failed where the file alone passed): 0.930 of all, 14 true
# refusals (6 signals whose green windows the budget cannot reach, 2 sets of signal windows
# that cannot all be met, 6 fuel-cell buses whose budgets, 1.17-1.5x the battery-blind road
# minimum, a charge-sustaining 85 kW fuel cell cannot hold: 1.2x those budgets solve), 1.000
# of the solved. Before item 2, 4 of 300 battery-electric results at a limit were refused
# "not verified" (1.3 %): the bar on the solved breaks at a regression that size.
SEED = 2026_12_18  # the default run's cases (tests/picks.py)
_SHARE_BAR = {"default": (5 / 6, 1.0), "slow": (0.93, 0.99)}


def cases(pick):
    powertrain = pick.sampled_from(POWERTRAINS)
    n = pick.integers(1, 3)
    lengths = pick.floats_list(300, 1400, n)
    stops = np.round(np.concatenate([[0.0], np.cumsum(lengths)]), 1)
    end = float(stops[-1])
    steps = pick.integers(1, 4)  # a staircase of speed limits
    lim_pos = sorted({0.0, *[round(pick.floats(0, end), 1) for _ in range(steps - 1)]})
    kmh = [pick.sampled_from([30, 40, 50, 60, 70]) for _ in lim_pos]
    n_gr = pick.integers(0, 4)
    grade = None
    if n_gr:
        gp = sorted({round(pick.floats(0, end), 1) for _ in range(n_gr)})
        grade = {"position_m": gp, "percent": [round(pick.floats(-7, 7), 2) for _ in gp]}
    rows = []
    for k, s in enumerate(stops):
        row = {"position_m": float(s)}
        if k:
            row.update(dwell_s=round(pick.floats(0, 25), 1), max_time_s=1e4)  # budgets set below
        if k < n and pick.booleans():  # payload on half the stops
            row["load_kg"] = round(pick.floats(0, 5000), 0)
        rows.append(row)
    signals = []
    if pick.integers(0, 2) == 0:  # signals on a third of the routes
        for _ in range(pick.integers(1, 3)):
            j = pick.integers(0, n - 1)
            pos = round(stops[j] + pick.floats(0.2, 0.8) * (stops[j + 1] - stops[j]), 1)
            signals.append({"position_m": pos, "t_first_green_s": round(pick.floats(0, 60), 1),
                            "green_s": round(pick.floats(30, 60), 1), "red_s": round(pick.floats(10, 35), 1)})
    data = {"name": "campaign", "stops": rows, "speed_limit": {"position_m": lim_pos, "kmh": kmh}}
    if grade:
        data["grade"] = grade
    if signals:
        by_pos = {s["position_m"]: s for s in signals}  # one signal a position
        data["signals"] = [by_pos[p] for p in sorted(by_pos)]
    # budget over the road's minimum time (with signals more: a timetable that reaches a green)
    factors = [pick.floats(*((1.2, 1.8) if signals else (1.05, 1.6))) for _ in range(n)]
    base = socp.vehicle(powertrain=powertrain)
    vehicle = base.replace(mass_kg=base.mass_kg * pick.floats(0.85, 1.2),
                           auxiliary_power_w=pick.sampled_from([0.0, 5e3, 12e3, 25e3]))
    ds = pick.sampled_from([10.0, 15.0, 20.0])
    return data, factors, vehicle, ds


def _route(data, factors, vehicle):
    route = route_from_mapping(data, "campaign")
    budgets = np.ceil(np.asarray(factors) * road_minimum_times_s(route, vehicle) * 10) / 10
    return route.with_budgets(budgets)


def _gauss_mean(f, a, b, kinks):
    """Mean of f over [a, b], Gauss-Legendre (5 points) on each piece between kinks."""
    x, w = np.polynomial.legendre.leggauss(5)
    edges = np.concatenate([[a], [k for k in kinks if a < k < b], [b]])
    total = 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):
        total += 0.5 * (hi - lo) * np.sum(w * f(0.5 * (hi - lo) * x + 0.5 * (hi + lo)))
    return total / (b - a)


def independent_violations(route, vehicle, result) -> list[str]:
    """Every limit recomputed from ``route`` (the caller's, not the solver's copy) for the
    result's profile and forces; the names of the limits violated beyond the tolerance the
    project claims (REL_TOL of the rating, ``TOL['verification']``)."""
    veh, grid, ev = vehicle, result.grid, result.optimum
    tol = TOL["verification"]
    v, s = ev.v_mps, grid.positions_m
    z, ds = v * v, np.diff(s)
    f_m, f_g, f_b = ev.f_m_n, ev.f_g_n, ev.f_b_n
    ratio = veh.wheel_radius_m / veh.final_gear_ratio
    rated = max(veh.egu_power_max_w, veh.battery_power_max_w, veh.em_power_max_w)
    drag = 0.5 * veh.air_density_kgm3 * veh.drag_coefficient * veh.frontal_area_m2
    gp = route.grade_positions_m if route.grade_positions_m is not None else np.array([0.0])
    gv = route.grade_percent if route.grade_percent is not None else np.array([0.0])
    stops = route.stop_positions_m
    mid = 0.5 * (s[:-1] + s[1:])
    payload = route.payload_kg[np.clip(np.searchsorted(stops, mid) - 1, 0, route.n_intervals - 1)]
    mass = veh.mass_kg + payload

    def road(x, m):
        alpha = np.arctan(np.interp(x, gp, gv) / 100.0)
        return m * veh.gravity_mps2 * (veh.rolling_resistance * np.cos(alpha) + np.sin(alpha))

    kinks = np.concatenate([gp, route.speed_limit_positions_m])
    road_mean = np.array([_gauss_mean(lambda x: road(x, mass[k]), s[k], s[k + 1], gp) for k in range(ds.size)])
    f_t = (veh.effective_mass_kg + payload) * np.diff(z) / (2 * ds) + road_mean + drag * 0.5 * (z[:-1] + z[1:])
    bad = []
    if np.any(f_m < f_t - tol * veh.em_force_max_n):
        bad.append("brakes (F_M >= F_t)")
    # every node and every breakpoint inside a segment: z linear along it
    inner = kinks[(kinks > s[0]) & (kinks < s[-1])]
    seg = np.concatenate([np.arange(ds.size), np.arange(ds.size), np.searchsorted(s, inner, side="right") - 1])
    pos = np.concatenate([s[:-1], s[1:], inner])
    frac = (pos - s[seg]) / ds[seg]
    z_pt = z[seg] + frac * (z[seg + 1] - z[seg])
    v_pt = np.sqrt(np.maximum(z_pt, 0.0))
    f_em = f_m[seg] + road(pos, mass[seg]) - road_mean[seg] + drag * (z_pt - 0.5 * (z[seg] + z[seg + 1]))
    if np.any(f_em * ratio > veh.em_torque_max_nm * (1 + tol)) or np.any(f_em * ratio < veh.em_torque_min_nm - tol * veh.em_torque_max_nm):
        bad.append("EM torque")
    if np.any(f_em * v_pt > veh.em_power_max_w + tol * rated) or np.any(f_em * v_pt < veh.em_power_min_w - tol * rated):
        bad.append("EM power")
    lim_pos, lim = route.speed_limit_positions_m, route.speed_limit_mps
    v_lim = np.minimum(lim[np.clip(np.searchsorted(lim_pos, pos, side="right") - 1, 0, None)],
                       lim[np.clip(np.searchsorted(lim_pos, pos, side="left") - 1, 0, None)])
    if np.any(v_pt > v_lim + tol * lim.max()):
        bad.append("speed limit")
    if np.any(np.abs(np.interp(stops, s, v)) > tol * lim.max()):
        bad.append("stops")
    dt = 2 * ds / (v[:-1] + v[1:])
    need = np.maximum(veh.em_efficiency * f_m, f_m / veh.em_efficiency) + veh.auxiliary_power_w * dt / ds
    for vn in (v[:-1], v[1:]):
        if np.any(f_b * vn > veh.battery_power_max_w + tol * rated) or np.any(f_b * vn < veh.battery_power_min_w - tol * rated):
            bad.append("battery power")
        if veh.has_generator and (np.any(f_g * vn > veh.egu_power_max_w + tol * rated) or np.any(f_g < -tol * veh.em_force_max_n)):
            bad.append("generator power")
        supply = f_g + f_b - veh.battery_resistance_ohm * vn * f_b**2 / veh.battery_voltage_v**2
        if np.any(vn * (need - supply) > tol * rated):
            bad.append("power balance (with the auxiliary load)")
    planned = grid.route  # the route with its halts at red signals as stops
    if route.signals is None:
        drive = np.array([dt[(mid > a) & (mid < b)].sum() for a, b in zip(stops[:-1], stops[1:])])
        if np.any(drive > route.budget_s * (1 + tol)):
            bad.append("budgets")
    else:
        sig = route.signals
        depart = np.cumsum(planned.dwell_s) + np.concatenate([[0.0], np.cumsum(planned.budget_s)])
        cum = np.concatenate([[0.0], np.cumsum(dt)])
        for i, p in enumerate(sig.position_m):
            k = int(np.argmin(np.abs(s - p)))
            at_stop = np.flatnonzero(np.isclose(planned.stop_positions_m, p, atol=1e-6))
            if at_stop.size:  # halted at the line: it leaves on its timetable
                t = depart[at_stop[0]]
            else:
                j = int(np.searchsorted(planned.stop_positions_m, p) - 1)
                k0 = int(np.argmin(np.abs(s - planned.stop_positions_m[j])))
                t = depart[j] + cum[k] - cum[k0]
            n = max(0, math.floor((t - sig.first_green_s[i]) / sig.cycle_s[i]))  # red before the first green
            starts = sig.first_green_s[i] + np.array([m for m in (n - 1, n, n + 1) if m >= 0]) * sig.cycle_s[i]
            outside = np.maximum(np.maximum(starts - t, t - starts - sig.green_s[i]), 0.0)
            if np.min(outside) > tol * sig.cycle_s[i]:
                bad.append(f"signal {i + 1} passed on red")
    return sorted(set(bad))


def _one(case, outcomes):
    data, factors, vehicle, ds = case
    route = _route(data, factors, vehicle)
    try:
        result = socp.solve(route, vehicle, ds)
    except (InputError, SocpError) as exc:
        assert str(exc)
        outcomes.append(("refused", vehicle.powertrain, f"{type(exc).__name__}: {exc}"))
        return
    if result.ok:
        bad = independent_violations(route, vehicle, result)
        assert not bad, f"verified, but the independent recomputation finds: {bad}"
    outcomes.append(("ok" if result.ok else result.status, vehicle.powertrain, ""))


def _campaign(examples: int, seeded: bool = True):
    """The outcomes of ``examples`` cases: seeded (the same whatever is installed or run
    before, ``tests/picks.py``) or drawn by hypothesis (derandomized; it shrinks a failure)."""
    outcomes = []
    if seeded:
        for case in seeded_cases(cases, examples, SEED):
            _one(case, outcomes)
        return outcomes

    @settings(max_examples=examples, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(strategy(cases))
    def run(case):
        _one(case, outcomes)

    run()
    return outcomes


def _check_shares(outcomes, bar):
    """Every budget is at least 1.05 x the road's own minimum time: refusing one is wrong
    (issue 25, item 4). Of all examples and of those solved (not refused: a signal whose
    green windows the timetable cannot reach is a true refusal), the shares converged and
    verified are held to the bars."""
    wrong = [o for o in outcomes if "time budget infeasible" in o[2]]
    assert not wrong, wrong
    solved = [o for o in outcomes if o[0] != "refused"]
    share_all = sum(o[0] == "ok" for o in outcomes) / len(outcomes)
    share_solved = sum(o[0] == "ok" for o in solved) / max(len(solved), 1)
    if os.environ.get("SOCP_CAMPAIGN_LOG"):
        with open(os.environ["SOCP_CAMPAIGN_LOG"], "a") as f:
            f.write(f"{len(outcomes)} examples: ok {share_all:.3f} of all, {share_solved:.3f} of the solved\n")
            f.writelines(f"  {o}\n" for o in outcomes if o[0] != "ok")
    assert share_all >= bar[0] and share_solved >= bar[1], [o for o in outcomes if o[0] != "ok"]


def test_campaign_few():
    _check_shares(_campaign(int(os.environ.get("SOCP_CAMPAIGN_EXAMPLES", "6"))), _SHARE_BAR["default"])


@pytest.mark.slow
def test_campaign_many():
    # SOCP_CAMPAIGN_HYPOTHESIS=1: hypothesis's draws instead (to explore, and shrink a failure)
    outcomes = _campaign(int(os.environ.get("SOCP_CAMPAIGN_EXAMPLES", "200")),
                         seeded=os.environ.get("SOCP_CAMPAIGN_HYPOTHESIS") != "1")
    assert {o[1] for o in outcomes} == set(POWERTRAINS)
    _check_shares(outcomes, _SHARE_BAR["slow"])


def test_the_independent_recomputation_can_fail(short_route):
    # the check is not one that cannot fail: a verified result with one force pushed past a limit
    vehicle = socp.vehicle(powertrain="battery-electric")
    result = socp.solve(short_route, vehicle, 10.0)
    assert result.ok and independent_violations(short_route, vehicle, result) == []
    k = int(np.argmax(result.optimum.f_m_n))
    result.optimum.f_m_n[k] = 1.01 * vehicle.em_force_max_n
    assert "EM torque" in independent_violations(short_route, vehicle, result)
    k = int(np.argmin(np.abs(result.grid.positions_m - 600.0)))  # inside the route's 30 km/h stretch
    result.optimum.v_mps[k] = 30 / 3.6 + 1.0
    assert "speed limit" in independent_violations(short_route, vehicle, result)
