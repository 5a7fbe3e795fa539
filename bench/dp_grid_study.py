"""Grid study of the dynamic-programming reference: is the DP-SCP gap a grid artefact?

Run (about 20 min on 2 cores; --quick: the ds = 20 m table only, about 1 min):

    python bench/dp_grid_study.py

It solves the built-in two-interval line ``model/lines/dp_line.toml`` (1.2 km) by SCP
(``socp.solve``) and by dynamic programming on the original problem (``socp.dp.solve_dp``)
on the same distance grid, refining the DP's speed grid and battery grid separately and
together, and the battery range. "DP MJ" is the exact re-evaluation of the DP speed
profile (optimal exact power split, as the SCP reports its own); gap = (DP - SCP) / SCP.
"own gap": the DP's own power split, also exactly verified. "str. gap": the DP profile
slowed per interval to use its budget exactly (socp.dp.stretch_to_budgets), driven exactly.
Slack: budget minus the DP's time per interval; mu*slack its first-order fuel cost. Writes the table to
``bench/results/dp_grid_study.txt`` (and prints it).

Another bus (issue 30): ``--vehicle examples/vehicles/fuel_cell_bus.toml --route
tests/data/dp_payload_line.toml`` runs the study of ``STUDY_BUS`` on that bus's own
objective (hydrogen kg, battery energy kWh, energy cost EUR; gaps in % of the SCP's) and
writes ``bench/results/dp_grid_study_<vehicle file>.txt`` (about 15 min for the fuel cell).
A range "-" is the DP's default (``solve_dp``'s ``battery_range_j``).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import socp
from socp.model import Vehicle, load_route
from socp.model import line_path
from socp.model.units import KWH_J
from socp.apps.dp import solve_dp, warm_up
from socp.cli.options import load_vehicle_option
from socp.io import powertrains as words

ROOT = Path(__file__).resolve().parents[1]
ROUTE = line_path("dp_line")
OUT = ROOT / "bench" / "results" / "dp_grid_study.txt"

W_KWH = (Vehicle().battery_energy_max_j - Vehicle().battery_energy_min_j) / KWH_J

# (title, ds, [(n_speed, n_battery, battery range in kWh), ...])
STUDY = [
    ("speed grid refined (battery 45 kJ steps)", 10.0, [(21, 81, 0.5), (41, 81, 0.5), (81, 81, 0.5), (161, 81, 0.5),
                                                        (321, 81, 0.5)]),
    ("battery grid refined (81 speed levels)", 10.0, [(81, 41, 0.5), (81, 161, 0.5), (81, 321, 0.5)]),
    ("battery range at 22.5 kJ steps (1.0 kWh = the whole window, a relaxation)", 10.0,
     [(81, 81, 0.25), (81, 321, 1.0)]),
    ("both refined", 10.0, [(41, 41, 0.5), (161, 161, 0.5)]),
    ("ds = 20 m (the grid of tests/test_dp.py)", 20.0, [(21, 21, 0.25), (41, 41, 0.25), (41, 81, 0.25), (81, 81, 0.25),
                                                        (161, 161, 0.25)]),
]
QUICK = [STUDY[-1][:2] + ([(21, 21, 0.25), (41, 41, 0.25), (41, 81, 0.25)],)]

# any other bus, at ds = 10 m (the default of both): None = the DP's default battery range
STUDY_BUS = [
    ("speed grid refined (default battery grid)", 10.0, [(21, 81, None), (41, 81, None), (81, 81, None),
                                                         (161, 81, None)]),
    ("battery grid refined (81 speed levels, default range)", 10.0, [(81, 41, None), (81, 161, None),
                                                                     (81, 321, None)]),
    ("battery range (81 speed levels, 81 battery points)", 10.0, [(81, 81, 1.0), (81, 81, 0.5)]),
    ("both refined", 10.0, [(161, 161, None)]),
]

def header(unit: str = "MJ") -> str:
    return (f"{'n_speed':>7s} {'n_batt':>6s} {'step kJ':>7s} {'range kWh':>9s} {'DP ' + unit:>9s} {'gap %':>7s} "
            f"{'own gap %':>9s} {'str. gap %':>10s} {'slack s':>11s} {'mu*slack ' + unit:>12s} {'passes':>6s} "
            f"{'DP s':>7s} {'ok':>3s}")


HEADER = header()


def row(res, scp_objective: float, range_kwh: float | None) -> str:
    """One DP run against the SCP, on the powertrain's own objective (the hybrid's: fuel MJ)."""
    s = res.summary()
    gap = 100 * (res.objective - scp_objective) / scp_objective
    own = 100 * (res.objective_own_split - scp_objective) / scp_objective
    stretched = 100 * (res.objective_stretched - scp_objective) / scp_objective
    slack = ",".join(f"{x:.2f}" for x in s["slack_s"])
    verified = res.verified and res.stretched_verified
    ok = "yes" if verified and not res.range_touched else ("rng" if verified else "NO")
    value = f"{res.objective:9.4f}" if abs(res.objective) >= 1 else f"{res.objective:9.6f}"
    slack_cost = f"{res.slack_objective:12.4f}" if abs(scp_objective) >= 1 else f"{res.slack_objective:12.6f}"
    rng = f"{range_kwh:9.2f}" if range_kwh is not None else f"{res.battery_range_j / KWH_J:8.2f}*"
    return (f"{res.n_speed:7d} {res.n_battery:6d} {res.battery_step_j / 1e3:7.2f} {rng} {value} "
            f"{gap:+7.3f} {own:+9.3f} {stretched:+10.3f} {slack:>11s} {slack_cost} "
            f"{res.n_dp_solves:6d} {res.run_time_s:7.1f} {ok:>3s}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only the ds = 20 m table, coarse grids")
    ap.add_argument("--out", type=Path, default=None, help=f"result file (default {OUT.relative_to(ROOT)}, or "
                    "bench/results/dp_grid_study_<vehicle file>.txt with --vehicle)")
    ap.add_argument("--vehicle", type=Path, default=None, help="vehicle TOML (default: the paper's hybrid and STUDY; "
                    "another bus runs STUDY_BUS on its own objective)")
    ap.add_argument("--route", type=Path, default=None, help=f"route TOML (default {ROUTE.name})")
    args = ap.parse_args()
    route = load_route(args.route or ROUTE)
    vehicle = load_vehicle_option(str(args.vehicle)) if args.vehicle else Vehicle()
    out = args.out or (OUT.with_name(f"dp_grid_study_{args.vehicle.stem}.txt") if args.vehicle else OUT)
    study = STUDY_BUS if args.vehicle else (QUICK if args.quick else STUDY)
    compile_s = warm_up()
    width = (vehicle.battery_energy_max_j - vehicle.battery_energy_min_j) / KWH_J
    options = "".join(f" --{k} {v}" for k, v in (("vehicle", args.vehicle), ("route", args.route)) if v is not None)
    lines = [
        "DP grid study: " + route.name + f" ({route.length_m:.0f} m, {route.n_intervals} intervals), "
        + (f"{args.vehicle.name} ({vehicle.powertrain}, auxiliary load {vehicle.auxiliary_power_w / 1e3:g} kW)"
           if args.vehicle else "default bus"),
        f"command: PYTHONPATH=. python bench/dp_grid_study.py{' --quick' if args.quick else ''}{options}",
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load average "
        f"{', '.join(f'{x:.1f}' for x in os.getloadavg())} at start; numba compile/cache load {compile_s:.1f} s (not in DP s)",
        f"battery window W = {width:.2f} kWh; ranges <= W/2 restrict (every profile window-feasible), W relaxes; "
        "'*': the DP's default range",
        "ok: the DP's own split, its exact split and the stretched profile pass socp.verify, and the battery "
        "range is not reached ('rng': reached)",
        "",
    ]
    print("\n".join(lines), flush=True)
    scp_cache: dict[float, tuple[float, float]] = {}
    for title, ds, cases in study:
        if ds not in scp_cache:
            socp.solve(route, vehicle, ds=ds)  # warm (numba cache, imports); the timed solve follows
            t = time.perf_counter()
            result = socp.solve(route, vehicle, ds=ds)
            wall = time.perf_counter() - t
            assert result.ok, result.status
            scp_cache[ds] = (result.summary()[words.of(vehicle).headline.key], wall)
        scp_objective, scp_s = scp_cache[ds]
        headline = words.of(vehicle).headline
        block = [f"== {title}; ds = {ds:g} m; SCP {headline.label} {scp_objective:.6g} {headline.unit} (verified), "
                 f"SCP run time {scp_s:.2f} s", header(headline.unit)]
        print("\n".join(block), flush=True)
        for n_speed, n_battery, range_kwh in cases:
            res = solve_dp(route, vehicle, ds=ds, n_speed=n_speed, n_battery=n_battery,
                           battery_range_j=None if range_kwh is None else range_kwh * KWH_J)
            block.append(row(res, scp_objective, range_kwh))
            print(block[-1], flush=True)
        block.append("")
        lines.extend(block)
        print(flush=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
