"""Sensitivities, the derivative of the SCP's fixed point, against central differences of
full solves on lines generated at random (issue 29: within 3 %)."""

import dataclasses

import numpy as np
import pytest
from bench_sensitivity import TIGHT_EPS, bench_vehicle, central, differences, error, random_line
from conftest import DATA, rel

import socp
from socp.assemble import build_scp_problem, relinearise
from socp.assemble.chargers import CHARGE_PREMIUM
from socp.assemble.reference_derivative import reference_derivative
from socp.core import sensitivity
from socp.core.gmres import gmres
from socp.core.sensitivity import sensitivities
from socp.core.kkt import soc_projection_derivative
from socp.model import SignalPlan, load_route, make_grid
from socp.model.chargers import ChargerSizing, Chargers

RTOL = 0.03  # the bound; a figure that hardly matters is judged against the largest of its kind


def check_against_full_solves(route, vehicle):
    """Every sensitivity of a solve at the default tolerance within RTOL of the central
    differences of full solves (``bench_sensitivity.differences``)."""
    result = socp.solve(route, vehicle)
    assert result.ok
    sens = result.sensitivities
    assert sens.method == "fixed point" and sens.gmres_steps > 0
    fd = differences(route, vehicle, sens.objective_unit)
    budgets = np.array([d for d, _ in fd["per_budget_s"]])
    # more time never costs more (a budget that does not bind: 0, to the solves' accuracy)
    assert np.all(budgets < 1e-4 * np.max(np.abs(budgets)))
    assert fd["per_mass_kg"][0] > 0
    for key, value in fd.items():
        pairs = zip(sens.per_budget_s, value) if key == "per_budget_s" else [(getattr(sens, key), value)]
        for j, (reported, (d, yardstick)) in enumerate(pairs):
            assert error(reported, d, yardstick) <= RTOL, f"{key} {j}: {reported:.6g} against {d:.6g}"
    return sens


@pytest.mark.parametrize("seed", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_battery_electric_bus_with_payload_and_auxiliaries(seed):
    bev = bench_vehicle("battery-electric")  # 12 kW auxiliaries; the random line has a payload
    route = random_line(seed, bev)
    sens = check_against_full_solves(route, bev)
    assert sens.objective_unit == "kWh" and sens.per_generator_scale is None


@pytest.mark.parametrize("seed", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_series_hybrid(seed):
    hybrid = socp.vehicle(powertrain="series-hybrid")
    sens = check_against_full_solves(random_line(seed, hybrid), hybrid)
    assert sens.objective_unit == "MJ"


@pytest.mark.slow
@pytest.mark.parametrize("powertrain", ["plug-in-series", "fuel-cell"])
def test_the_other_powertrains(powertrain):
    veh = bench_vehicle(powertrain)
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
    assert error(reported, fd, 0.0) <= RTOL
    assert result.sensitivities.per_common_charger_kw == reported  # the only charger: moving them all is moving it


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


def test_budgets_of_a_timetable_set_the_waits_too():
    # a bus that keeps its timetable waits out what an interval leaves unused, auxiliaries
    # on: the last budget binds nothing on the drive and costs its wait (re-assembled, not
    # only the schedule row)
    bev = bench_vehicle("battery-electric")
    route = dataclasses.replace(random_line(1, bev), timetable=True)
    result = socp.solve(route, bev)
    assert result.ok and route.keeps_timetable
    j = route.n_intervals - 1

    def used(t):
        b = route.budget_s.copy()
        b[j] = t
        return socp.solve(route.with_budgets(b), bev, eps_mps=TIGHT_EPS).summary(
            reference=False, sensitivities=False)["battery_energy_used_kwh"]
    fd = central(used, float(route.budget_s[j]), 0.02)
    assert fd > 0  # 12 kW of auxiliaries while waiting
    assert error(result.sensitivities.per_budget_s[j], fd, 0.0) <= RTOL


def test_a_timetables_data_are_affine_in_each_budget(monkeypatch):
    # the per-budget figures of a timetable are one-sided differences (one re-assembly a
    # budget, core/sensitivity.py): exact only where the data are affine in the budget, so
    # steps a thousand times apart give the same slopes (a curvature would show at O(h))
    import socp.core.sensitivity as sensitivity

    cycle = socp.filter_cycle("manhattan")
    r = cycle.result
    assert r.ok and r.grid.route.keeps_timetable
    slopes = {}
    for step in (1e-4, 1e-1):
        monkeypatch.setattr(sensitivity, "RELATIVE_STEP", step)
        slopes[step] = np.array(sensitivity.sensitivities(r.grid, r.vehicle, r.dual_point).per_budget_s)
    assert np.all(np.isfinite(slopes[1e-4])) and np.any(slopes[1e-4] != 0)
    scale = np.max(np.abs(slopes[1e-4]))
    assert np.max(np.abs(slopes[1e-1] - slopes[1e-4])) <= 1e-8 * scale


def test_gmres_solves_a_preconditioned_system():
    rng = np.random.default_rng(6)
    n = 60
    base = np.diag(rng.uniform(1, 3, n)) + 0.1 * rng.standard_normal((n, n))
    coupling = 0.3 * np.outer(rng.standard_normal(n), rng.standard_normal(n)) / n
    A = base + coupling
    b = rng.standard_normal(n)
    inverse = np.linalg.inv(base)
    x, steps, converged = gmres(lambda v: A @ v, lambda v: inverse @ v, b, np.zeros(n), 1e-12, 40)
    assert converged and steps <= 5  # the preconditioned matrix is the identity plus rank one
    assert np.allclose(A @ x, b, rtol=0, atol=1e-10)
    _, _, converged = gmres(lambda v: A @ v, lambda v: v, b, np.zeros(n), 1e-12, 3)
    assert not converged  # unpreconditioned, three steps do not reach 1e-12


def test_an_unsolved_adjoint_falls_back_to_the_envelope_and_says_so(monkeypatch):
    result = socp.solve(load_route(DATA / "short_line.toml"))
    assert result.sensitivities.method == "fixed point"
    envelope = sensitivities(result.grid, result.vehicle, result.dual_point, envelope=True)
    monkeypatch.setattr(sensitivity, "GMRES_MAX_STEPS", 1)
    fallen = sensitivities(result.grid, result.vehicle, result.dual_point)
    assert fallen.method.startswith("envelope (sensitivities: GMRES") and envelope.method == "envelope"
    assert fallen.per_budget_s == envelope.per_budget_s and fallen.per_mass_kg == envelope.per_mass_kg


def _sized_charger_line(lower_kw: float, kwh_per_kw: float):
    """The line of ``test_charger_power`` with its charger's power sized at a price (kWh of
    battery energy per kW), and the objective of the same line driven at a fixed power."""
    route = load_route(DATA / "short_line.toml")
    bev = socp.vehicle(powertrain="battery-electric", auxiliary_power_kw=10.0, battery_energy_max_kwh=3.0,
                       battery_energy_min_kwh=0.2, battery_energy_start_kwh=1.68, battery_energy_end_min_kwh=0.2)
    at = np.array([640.0])
    sized = dataclasses.replace(route, chargers=Chargers(at, np.array([1.0]), True,
                                                         ChargerSizing(lower_kw * 1e3, 200e3, kwh_per_kw)))
    eta = bev.charger_efficiency

    def energy(power_w):  # the objective without the charger's price: nothing sized, the power held
        r = socp.solve(dataclasses.replace(route, chargers=Chargers(at, np.array([power_w]))), bev, eps_mps=TIGHT_EPS)
        s = r.summary(reference=False, sensitivities=False)
        return s["battery_energy_start_kwh"] - s["battery_energy_end_kwh"] + eta * (1 + CHARGE_PREMIUM) * s["grid_energy_kwh"]
    return socp.solve(sized, bev), energy


@pytest.mark.parametrize("lower_kw, kwh_per_kw, where", [(55.0, 0.78e-4, "inside"), (70.0, 1.0, "lower")])
def test_sized_common_charger_power(lower_kw, kwh_per_kw, where):
    # the energy a kW more of the sized common power saves, the power held where the solve
    # chose it: inside its bounds (0.78e-4 kWh per kW: the energy's slope meets the price
    # where it is smooth, near 68.6 kW) or at its lower bound (a price far above any saving)
    result, energy = _sized_charger_line(lower_kw, kwh_per_kw)
    assert result.ok
    power = float(np.asarray(result.optimum.own["charger_power_w"]).reshape(-1)[0])
    assert (abs(power - lower_kw * 1e3) < 1.0) == (where == "lower")
    sens = result.sensitivities
    assert sens.method == "fixed point" and sens.per_charger_kw is None
    fd = central(energy, power, 100.0) * 1e3
    assert fd < 0  # a stronger charger saves energy on this line
    assert error(sens.per_common_charger_kw, fd, 0.0) <= RTOL, (sens.per_common_charger_kw, fd)
    if where == "inside":  # at an optimum inside the bounds the saving is about the price (the envelope's figure)
        assert rel(-sens.per_common_charger_kw, kwh_per_kw) < 0.1


def test_sized_common_charger_power_of_a_day(tmp_path):
    # three trips of the charger line (conftest.day_toml), the pack at 1.5 times: the day is
    # feasible from about 69.0 kW at every charger; held at a lower bound of 69.1 kW the
    # chargers bind and each kW more saves about 0.013 kWh (smooth there: within 30 W)
    from conftest import day_toml

    from socp.apps.day import solve_day
    from socp.model.day import load_day

    path = tmp_path / "day.toml"
    path.write_text(day_toml(3, 60.0, "sized day"))
    day = load_day(path)
    veh = day.vehicle.resized(battery_scale=1.5)
    result = socp.solve(day.joined(sizing=ChargerSizing(69.1e3, 200e3, 1.0)).route, veh, 10.0)
    assert result.ok
    power = float(np.asarray(result.optimum.own["charger_power_w"]).reshape(-1)[0])
    assert abs(power - 69.1e3) < 1.0  # at the lower bound: the price is far above any saving
    eta = veh.charger_efficiency

    def energy(power_w):  # the day at a fixed power at every charger (socp day --charger-kw)
        s = solve_day(day, veh, 10.0, charger_kw=power_w / 1e3, eps_mps=TIGHT_EPS).result.summary(
            reference=False, sensitivities=False)
        return s["battery_energy_start_kwh"] - s["battery_energy_end_kwh"] + eta * (1 + CHARGE_PREMIUM) * s["grid_energy_kwh"]
    fd = central(energy, power, 30.0) * 1e3
    assert fd < 0
    assert error(result.sensitivities.per_common_charger_kw, fd, 0.0) <= RTOL, (result.sensitivities.per_common_charger_kw, fd)


@pytest.mark.parametrize("scale, lower_kw, where", [(1.5, 20.0, "inside"), (3.0, 40.0, "lower")])
def test_sized_charger_power_per_battery_scale(tmp_path, scale, lower_kw, where):
    # how the day's optimum moves its sized common power with the battery scale, against a
    # central difference of full solves: at 1.5 the battery floor fixes the power (about 69 kW,
    # test above) and a larger pack needs less; at 3 (about 34 kW) a lower bound of 40 kW holds
    # it: 0 kW per unit of scale
    from conftest import day_toml

    from socp.model.day import load_day

    path = tmp_path / "day.toml"
    path.write_text(day_toml(3, 60.0, "sized day"))
    day = load_day(path)
    route = day.joined(sizing=ChargerSizing(lower_kw * 1e3, 200e3, 1.0)).route

    def power_kw(x):
        r = socp.solve(route, day.vehicle.resized(battery_scale=x), 10.0, eps_mps=TIGHT_EPS)
        assert r.ok
        return float(np.asarray(r.optimum.own["charger_power_w"]).reshape(-1)[0]) / 1e3, r

    power, result = power_kw(scale)
    slope = result.sensitivities.charger_kw_per_battery_scale
    # asked alone it is the same figure; the envelope has no fixed-point system to give it
    alone = sensitivities(result.grid, result.vehicle, result.dual_point, keys=("charger_kw_per_battery_scale",))
    assert alone.charger_kw_per_battery_scale == slope
    assert sensitivities(result.grid, result.vehicle, result.dual_point, envelope=True).charger_kw_per_battery_scale is None
    if where == "lower":
        assert abs(power - lower_kw) < 1e-3 and slope == 0.0, (power, slope)
        return
    assert lower_kw + 1.0 < power < 199.0
    h = 0.02
    fd = (power_kw(scale + h)[0] - power_kw(scale - h)[0]) / (2 * h)
    assert fd < 0  # a larger pack needs a weaker charger
    assert rel(slope, fd) <= RTOL, (slope, fd)


def test_sensitivities_beside_the_re_drive_are_those_after_it(tmp_path):
    # ScpSolver.run(sensitivities=keys) computes them on a thread during the exact re-drive
    # (core/ahead.py): the same figures as asking the result afterwards, to the last bit
    from conftest import day_toml

    from socp.model.day import load_day

    path = tmp_path / "day.toml"
    path.write_text(day_toml(3, 60.0, "sized day"))
    day = load_day(path)
    route = day.joined(sizing=ChargerSizing(20e3, 200e3, 1.0)).route
    veh = day.vehicle.resized(battery_scale=1.5)
    keys = ("per_battery_scale", "per_common_charger_kw", "charger_kw_per_battery_scale")
    grid = make_grid(route, 10.0)
    beside = socp.ScpSolver(grid, veh).run(sensitivities=keys)
    assert beside.ok and beside._ahead is not None and beside._ahead[1] is not None
    after = socp.ScpSolver(grid, veh).run()
    assert after.ok and after._ahead is None
    np.testing.assert_array_equal(beside.speed_mps, after.speed_mps)
    got, want = beside.sensitivities_of(keys), after.sensitivities_of(keys)
    assert got is beside._ahead[1]
    for key in keys:
        assert getattr(got, key) == getattr(want, key), key
    assert got.per_battery_scale is not None and got.charger_kw_per_battery_scale is not None
    # keys it was not asked for are computed when asked, not taken from the thread's
    assert beside.sensitivities_of(("per_mass_kg",)).per_mass_kg is not None
