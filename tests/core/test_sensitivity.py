"""Sensitivities, the derivative of the SCP's fixed point, against central differences of
full solves on lines generated at random (issue 29: within 3 %)."""

import dataclasses

import numpy as np
import pytest
from conftest import DATA

import socp
from socp.assemble import build_scp_problem, relinearise
from socp.assemble.chargers import CHARGE_PREMIUM
from socp.assemble.reference_derivative import reference_derivative
from socp.core.kkt import soc_projection_derivative
from socp.core.reference import minimum_time_profile
from socp.model import InputError, Route, SignalPlan, load_route, make_grid
from socp.model.chargers import Chargers
from socp.model.units import KWH_J

RTOL = 0.03  # the bound; a figure that hardly matters is judged against the largest of its kind
TIGHT_EPS = 1e-6  # the full solves of the differences: converged far below what h moves
BUDGET_STEP_S = 0.02  # the optimum is curved in the budgets (a 0.5 s step: 30 % off, 0.1 s: 4 %, 0.02 s: 2e-5)
RELATIVE_STEP = 2e-3  # of a size or the mass
KMH = 1 / 3.6


def random_line(seed: int, vehicle, intervals: int = 4) -> Route:
    """Stops 400-1000 m apart, a speed limit of 30-60 km/h that changes within intervals, a
    grade of +-3 %, a payload per interval and budgets 1.05-1.3x the fastest drive."""
    rng = np.random.default_rng(seed)
    stops = np.concatenate([[0.0], np.cumsum(rng.uniform(400, 1000, intervals))])
    lim_pos = np.unique(np.concatenate([[0.0], rng.uniform(0, stops[-1], intervals)]))
    grade_pos = np.linspace(0.0, stops[-1], intervals + 2)
    route = Route(stop_positions_m=stops, budget_s=np.full(intervals, 1e4), dwell_s=rng.uniform(5, 20, intervals + 1),
                  speed_limit_positions_m=lim_pos, speed_limit_mps=rng.choice([30.0, 40.0, 50.0, 60.0], lim_pos.size) * KMH,
                  grade_positions_m=grade_pos, grade_percent=rng.uniform(-3, 3, grade_pos.size),
                  payload_kg=rng.uniform(0, 4000, intervals), name=f"random line {seed}")
    _, t_min = minimum_time_profile(make_grid(route, 10.0), vehicle)
    return route.with_budgets(rng.uniform(1.05, 1.3, intervals) * t_min)


def headline(result) -> float:
    """The figure the objective is: fuel (MJ), battery energy (kWh) or cost (EUR)."""
    s = result.summary(reference=False, sensitivities=False)
    unit = result.sensitivities.objective_unit
    return {"MJ": s.get("fuel_mj"), "kWh": s["battery_energy_used_kwh"], "EUR": s.get("cost_eur")}[unit]


def central(solve_at, value: float, h: float) -> float:
    """(f(value + h) - f(value - h)) / 2h of full solves, one-sided where a side is no
    valid input."""
    sides = []
    for v in (value + h, value - h, value):
        try:
            sides.append(solve_at(v))
        except InputError:
            sides.append(None)
        if len(sides) == 2 and None not in sides:
            return (sides[0] - sides[1]) / (2 * h)
    up, down, here = sides
    return (up - here) / h if down is None else (here - down) / h


def vehicle_fd(route, vehicle, field: str, h: float, scale: float = 1.0) -> float:
    def at(v):
        r = socp.solve(route, vehicle.replace(**{field: v}), eps_mps=TIGHT_EPS)
        assert r.ok
        return headline(r)
    return central(at, getattr(vehicle, field), h) * scale


def budget_fd(route, vehicle, j: int) -> float:
    def at(t):
        b = route.budget_s.copy()
        b[j] = t
        r = socp.solve(route.with_budgets(b), vehicle, eps_mps=TIGHT_EPS)
        assert r.ok
        return headline(r)
    return central(at, float(route.budget_s[j]), BUDGET_STEP_S)


def assert_within(reported, fd, yardstick, what):
    """Within RTOL of the difference, or of ``yardstick`` where the figure hardly matters."""
    assert abs(reported - fd) <= RTOL * max(abs(fd), yardstick), f"{what}: {reported:.6g} against {fd:.6g}"


def check_against_full_solves(route, vehicle):
    result = socp.solve(route, vehicle)
    assert result.ok
    sens = result.sensitivities
    fd_budget = np.array([budget_fd(route, vehicle, j) for j in range(route.n_intervals)])
    assert np.all(fd_budget < 1e-4 * np.max(np.abs(fd_budget)))  # more time never costs more (a budget that
    # does not bind: 0, to the solves' accuracy)
    top3 = np.argsort(-np.abs(fd_budget))[:3]  # each on its own; the others against the largest
    for j in range(route.n_intervals):
        assert_within(sens.per_budget_s[j], fd_budget[j], 0.0 if j in top3 else np.max(np.abs(fd_budget)), f"budget {j}")
    mass = vehicle_fd(route, vehicle, "mass_kg", RELATIVE_STEP * vehicle.mass_kg)
    assert mass > 0
    assert_within(sens.per_mass_kg, mass, 0.0, "mass")
    battery = vehicle_fd(route, vehicle, "battery_scale", RELATIVE_STEP)
    assert_within(sens.per_battery_scale, battery, 0.0, "battery scale")
    # the window's top, per kWh, judged against the whole pack's figure per kWh of it
    kwh = vehicle.battery_energy_max_j / KWH_J
    top = vehicle_fd(route, vehicle, "battery_energy_max_j", RELATIVE_STEP * vehicle.battery_energy_max_j, KWH_J)
    assert_within(sens.per_battery_energy_max_kwh, top, abs(battery) / kwh, "battery energy max")
    if vehicle.has_generator:
        gen = vehicle_fd(route, vehicle, "generator_scale", RELATIVE_STEP)
        assert_within(sens.per_generator_scale, gen, 0.0, "generator scale")
        kw = vehicle.egu_power_max_w / 1e3
        egu = vehicle_fd(route, vehicle, "egu_power_max_w", RELATIVE_STEP * vehicle.egu_power_max_w, 1e3)
        assert_within(sens.per_egu_power_max_kw, egu, abs(gen) / kw, "generator power max")
    return sens


@pytest.mark.parametrize("seed", [1, 2])
def test_battery_electric_bus_with_payload_and_auxiliaries(seed):
    bev = socp.vehicle(powertrain="battery-electric", auxiliary_power_kw=12.0)
    route = random_line(seed, bev)
    sens = check_against_full_solves(route, bev)
    assert sens.objective_unit == "kWh" and sens.per_generator_scale is None


@pytest.mark.parametrize("seed", [1, 2])
def test_series_hybrid(seed):
    hybrid = socp.vehicle(powertrain="series-hybrid")
    sens = check_against_full_solves(random_line(seed, hybrid), hybrid)
    assert sens.objective_unit == "MJ"


@pytest.mark.slow
@pytest.mark.parametrize("powertrain", ["plug-in-series", "fuel-cell"])
def test_the_other_powertrains(powertrain):
    veh = socp.vehicle(powertrain=powertrain)
    check_against_full_solves(random_line(3, veh), veh)


def test_charger_power():
    # a pack that needs the charger at the first stop: its power binds
    route = dataclasses.replace(load_route(DATA / "short_line.toml"),
                                chargers=Chargers(position_m=np.array([640.0]), power_w=np.array([70e3])))
    bev = socp.vehicle(powertrain="battery-electric", auxiliary_power_kw=10.0, battery_energy_max_kwh=3.0,
                       battery_energy_min_kwh=0.2, battery_energy_start_kwh=1.68, battery_energy_end_min_kwh=0.2)
    result = socp.solve(route, bev)
    assert result.ok
    (reported,) = result.sensitivities.per_charger_kw
    eta = bev.charger_efficiency

    def objective(power_w):  # battery energy used less the charge, the grid energy at eta (and its premium)
        r = socp.solve(dataclasses.replace(route, chargers=Chargers(position_m=np.array([640.0]), power_w=np.array([power_w]))),
                       bev, eps_mps=TIGHT_EPS)
        s = r.summary(reference=False, sensitivities=False)
        return s["battery_energy_start_kwh"] - s["battery_energy_end_kwh"] + eta * (1 + CHARGE_PREMIUM) * s["grid_energy_kwh"]
    fd = central(objective, 70e3, 100.0) * 1e3
    assert fd < 0  # a stronger charger saves energy on the drive
    assert_within(reported, fd, 0.0, "charger")


def test_summary_json_and_no_sensitivities_without_convergence():
    result = socp.solve(load_route(DATA / "short_line.toml"))
    s = result.summary()
    assert set(s["sensitivities"]) >= {"objective_unit", "per_budget_s", "per_battery_scale", "per_generator_scale",
                                       "per_battery_energy_max_kwh", "per_egu_power_max_kw", "per_mass_kg"}
    assert "per_charger_kw" not in s["sensitivities"]  # no chargers on the line
    assert np.all(np.isfinite(s["sensitivities"]["per_budget_s"]))
    unconverged = socp.solve(load_route(DATA / "short_line.toml"), max_iterations=1, continuation=False)
    assert not unconverged.converged and unconverged.sensitivities is None
    assert unconverged.summary()["sensitivities"] == {}


@pytest.mark.parametrize("plan", [None, SignalPlan(window=(0, 2), halt=(False, False), tangent=(True, True))])
def test_reference_derivative_is_that_of_the_kernels(plan):
    # the tangent signal rows (kernels._signal_kernel) only where the plan asks for them
    route = socp.builtin_route() if plan is None else load_route(
        DATA.parents[1] / "examples" / "signal_line.toml").with_signal_plan(plan)
    grid = make_grid(route, 10.0)
    rng = np.random.default_rng(4)
    v = np.where(grid.is_stop, 0.0, rng.uniform(0.5, 15.0, grid.n_nodes))  # some below the tangents' floor
    problem = build_scp_problem(grid, socp.Vehicle(), v, use_numba=False)
    assert (problem.update.signal is not None) == (plan is not None)
    d = reference_derivative(problem, v)

    def values(at):
        relinearise(problem, at, use_numba=False)
        return problem.A.data.copy(), problem.b.copy(), problem.P.data.copy()
    h = 1e-6
    for i in rng.choice(np.flatnonzero(~grid.is_stop), 25, replace=False):
        up, down = values(v + h * (np.arange(v.size) == i)), values(v - h * (np.arange(v.size) == i))
        for part, u, dn in zip((d.a, d.b, d.p), up, down):
            mine = np.zeros(u.size)
            np.add.at(mine, part.pos[part.node == i], part.val[part.node == i])
            fd = (u - dn) / (2 * h)
            assert np.allclose(mine, fd, rtol=1e-6, atol=1e-7 * max(1.0, np.abs(fd).max()))


def _project(w):
    t, u = w[0], w[1:]
    nu = np.linalg.norm(u)
    if t >= nu:
        return w.copy()
    if t <= -nu:
        return np.zeros(3)
    return 0.5 * (1 + t / nu) * np.concatenate([[nu], u])


def test_soc_projection_derivative():
    rng = np.random.default_rng(5)
    w = rng.standard_normal((40, 3)) * [1.0, 2.0, 2.0]
    D = soc_projection_derivative(w)
    h = 1e-7
    for k in range(w.shape[0]):
        fd = np.column_stack([(_project(w[k] + h * e) - _project(w[k] - h * e)) / (2 * h) for e in np.eye(3)])
        assert np.allclose(D[k], fd, atol=1e-6)
