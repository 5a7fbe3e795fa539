"""Sensitivities against central differences of full solves, per powertrain, and what the
fixed point's derivative changes for ``socp size``.

    python bench/bench_sensitivity.py table    # the README's table (random line 1, ds 10 m)
    python bench/bench_sensitivity.py size     # socp size examples/size.toml, both gradients

``table``: for each powertrain, every sensitivity of a solve at the default tolerance (the
fixed point's derivative, ``core/sensitivity.py``, and the envelope theorem on the last
convex problem, the method before it) beside central differences of full solves at
``eps`` 1e-6; a figure that hardly matters is judged against the largest of its kind
(budgets: the largest budget's; the window's top and the generator's power: the whole
pack's or generator's per kWh or kW). ``size``: evaluations, solves and time of the sizing
with each gradient, in this process (``workers=0``) and as whole ``socp size`` processes.
The tests (``tests/core/test_sensitivity.py``) use the same lines and differences.
"""

from __future__ import annotations

import argparse
import functools
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import socp
from socp.core.reference import minimum_time_profile
from socp.model import InputError, Route, make_grid, powertrains
from socp.model.units import KWH_J

REPO = Path(__file__).resolve().parents[1]
TIGHT_EPS = 1e-6  # the full solves of the differences: converged far below what a step moves
# the optimum is curved in the budgets: on random line 1 (battery-electric) a 0.5 s step was
# 30 % off the limit, 0.1 s 4 %, 0.02 s 2e-5
BUDGET_STEP_S = 0.02
RELATIVE_STEP = 2e-3  # of a size or the mass
KMH = 1 / 3.6
POWERTRAINS = powertrains.names()  # every registered one (names live in the powertrains' homes)


def bench_vehicle(powertrain: str):
    """The default bus of each powertrain; one without a generator (battery-electric) with
    12 kW auxiliaries."""
    vehicle = socp.vehicle(powertrain=powertrain)
    return vehicle if vehicle.has_generator else socp.vehicle(powertrain=powertrain, auxiliary_power_kw=12.0)


def random_line(seed: int, vehicle, intervals: int = 4) -> Route:
    """Stops 400-1000 m apart, a speed limit of 30-60 km/h that changes within intervals, a
    grade of +-3 %, a payload per interval and budgets 1.05-1.3x the fastest drive (tighter
    ones bind for the battery-electric bus with auxiliaries, whose energy-optimal pace is brisk)."""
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


def headline(result, unit: str) -> float:
    """The figure the objective is: fuel (MJ), battery energy (kWh) or cost (EUR)."""
    s = result.summary(reference=False, sensitivities=False)
    return {"MJ": s.get("fuel_mj"), "kWh": s["battery_energy_used_kwh"], "EUR": s.get("cost_eur")}[unit]


def central(solve_at, value: float, h: float) -> float:
    """``(f(value + h) - f(value - h)) / 2h``, one-sided where a side is no valid input."""
    sides = []
    for v in (value + h, value - h):
        try:
            sides.append(solve_at(v))
        except InputError:
            sides.append(None)
    up, down = sides
    if up is not None and down is not None:
        return (up - down) / (2 * h)
    here = solve_at(value)
    return (up - here) / h if down is None else (here - down) / h


def differences(route, vehicle, unit: str) -> dict:
    """Central differences of full solves of each sensitivity, as ``{key: (difference,
    yardstick)}`` (``per_budget_s``: a list of them); the yardstick is what a figure that
    hardly matters is judged against (0: its own difference)."""
    def solved(r):
        assert r.ok, r.status
        return headline(r, unit)

    def of_field(field, h, scale=1.0):
        at = lambda v: solved(socp.solve(route, vehicle.replace(**{field: v}), eps_mps=TIGHT_EPS))  # noqa: E731
        return central(at, getattr(vehicle, field), h) * scale

    def of_budget(j):
        def at(t):
            b = route.budget_s.copy()
            b[j] = t
            return solved(socp.solve(route.with_budgets(b), vehicle, eps_mps=TIGHT_EPS))
        return central(at, float(route.budget_s[j]), BUDGET_STEP_S)

    budgets = np.array([of_budget(j) for j in range(route.n_intervals)])
    largest = float(np.max(np.abs(budgets)))
    # the three largest each on its own, unless one hardly matters (below 1e-3 of the
    # largest: a budget that does not bind, 0 to the full solves' accuracy); the others
    # against the largest
    own = set(np.argsort(-np.abs(budgets))[:3]) & set(np.flatnonzero(np.abs(budgets) >= 1e-3 * largest))
    out = {"per_budget_s": [(float(d), 0.0 if j in own else largest) for j, d in enumerate(budgets)],
           "per_mass_kg": (of_field("mass_kg", RELATIVE_STEP * vehicle.mass_kg), 0.0)}
    battery = of_field("battery_scale", RELATIVE_STEP)
    out["per_battery_scale"] = (battery, 0.0)
    kwh = vehicle.battery_energy_max_j / KWH_J
    out["per_battery_energy_max_kwh"] = (of_field("battery_energy_max_j", RELATIVE_STEP * vehicle.battery_energy_max_j,
                                                  KWH_J), abs(battery) / kwh)
    if vehicle.has_generator:
        gen = of_field("generator_scale", RELATIVE_STEP)
        out["per_generator_scale"] = (gen, 0.0)
        kw = vehicle.egu_power_max_w / 1e3
        out["per_egu_power_max_kw"] = (of_field("egu_power_max_w", RELATIVE_STEP * vehicle.egu_power_max_w, 1e3), abs(gen) / kw)
    return out


def error(reported: float, difference: float, yardstick: float) -> float:
    """Relative to the difference, or to the yardstick where the figure hardly matters."""
    return abs(reported - difference) / max(abs(difference), yardstick, 1e-300)


def table(seed: int = 1) -> list[dict]:
    from socp.core.sensitivity import sensitivities

    rows = []
    for powertrain in POWERTRAINS:
        vehicle = bench_vehicle(powertrain)
        route = random_line(seed, vehicle)
        result = socp.solve(route, vehicle)
        assert result.ok
        begin = time.perf_counter()
        fixed = sensitivities(result.grid, vehicle, result.dual_point)
        fixed_s = time.perf_counter() - begin
        begin = time.perf_counter()
        envelope = sensitivities(result.grid, vehicle, result.dual_point, envelope=True)
        envelope_s = time.perf_counter() - begin
        for key, fd in differences(route, vehicle, fixed.objective_unit).items():
            named = [(f"budget {j + 1}", j) for j in range(len(fd))] if key == "per_budget_s" else [(key, None)]
            for name, j in named:
                (d, yard), mine, env = (fd[j], getattr(fixed, key)[j], getattr(envelope, key)[j]) if j is not None else (
                    fd, getattr(fixed, key), getattr(envelope, key))
                rows.append({"powertrain": powertrain, "unit": fixed.objective_unit, "figure": name, "fixed_point": mine,
                             "central_difference": d, "yardstick": yard, "error": error(mine, d, yard),
                             "envelope": env, "envelope_error": error(env, d, yard)})
        rows.append({"powertrain": powertrain, "figure": "time_s", "fixed_point": fixed_s, "envelope": envelope_s,
                     "gmres_steps": fixed.gmres_steps, "nodes": result.grid.n_nodes})
    return rows


def print_table(rows: list[dict]) -> None:
    print("| powertrain | figure | fixed point | central difference | error | envelope (before) | error |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for r in rows:
        if r["figure"] == "time_s":
            continue
        judged = "" if not r["yardstick"] else " *"
        print(f"| {r['powertrain']} | {r['figure']} ({r['unit']}) | {r['fixed_point']:.5g} | {r['central_difference']:.5g} | "
              f"{100 * r['error']:.2f} %{judged} | {r['envelope']:.5g} | {100 * r['envelope_error']:.2f} %{judged} |")
    times = [r for r in rows if r["figure"] == "time_s"]
    print()
    print("Time of the sensitivities (s, in-process): " + ", ".join(
        f"{r['powertrain']} {r['fixed_point']:.3f} (envelope {r['envelope']:.3f}, {r['gmres_steps']} GMRES steps, "
        f"{r['nodes']} nodes)" for r in times))


_LAUNCH = """import functools, sys, socp.core.result as r, socp.core.sensitivity as s
if sys.argv[1] == "envelope":
    r.sensitivities = functools.partial(s.sensitivities, envelope=True)
from socp.cli import main
sys.exit(main(sys.argv[2:]))
"""


def size_both(file: str) -> dict:
    """The sizing with each gradient: in this process, then as whole processes."""
    import socp.core.result as result_module
    from socp.apps.sizing import load_size_file, size
    from socp.core.sensitivity import sensitivities

    out = {}
    for method in ("envelope", "fixed point"):
        result_module.sensitivities = functools.partial(sensitivities, envelope=method == "envelope")
        try:
            begin = time.perf_counter()
            sized = size(**load_size_file(file), workers=0, profile_points=0)
            wall = time.perf_counter() - begin
        finally:
            result_module.sensitivities = sensitivities
        d = sized.to_dict()
        with tempfile.TemporaryDirectory() as folder:
            begin = time.perf_counter()
            done = subprocess.run([sys.executable, "-c", _LAUNCH, "envelope" if method == "envelope" else "fixed",
                                   "size", file, "--json", "--workers", "0", "--no-plot", "--out", folder],
                                  capture_output=True, text=True)
            process = time.perf_counter() - begin
        assert done.returncode == 0, done.stderr
        whole = json.loads(done.stdout)
        out[method] = {"evaluations": d["evaluations"], "iterations": d["iterations"], "solves": d["solves"],
                       "sizes": d["sizes"], "total_cost_eur_per_100km": d["cost"]["total_cost_eur_per_100km"],
                       "in_process_s": wall, "process_s": process, "process_evaluations": whole["evaluations"],
                       "message": d["optimiser_message"]}
        print(method, out[method])
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=["table", "size"])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--file", default=str(REPO / "examples" / "size.toml"))
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "sensitivity.json"))
    args = ap.parse_args()
    path = Path(args.out)
    results = json.loads(path.read_text()) if path.exists() else {}
    command = f"python bench/bench_sensitivity.py {args.what}"
    if args.what == "table":
        rows = table(args.seed)
        print_table(rows)
        results["table"] = {"command": command, "seed": args.seed, "rows": rows}
    else:
        results["size"] = {"command": command, "file": str(Path(args.file).resolve().relative_to(REPO))
                           if Path(args.file).resolve().is_relative_to(REPO) else args.file, **size_both(args.file)}
    results.setdefault("machine", "shared 2-core machine")
    path.write_text(json.dumps(results, indent=2) + "\n")
    print(f"Wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
