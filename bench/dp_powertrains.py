"""The convexification gap of every powertrain (issue 30): ``socp validate-dp`` of the four
example buses, each on its own objective.

Run (about 5 min on 2 shared cores):

    python bench/dp_powertrains.py

Each example bus of ``examples/vehicles/`` is solved on ``tests/data/dp_payload_line.toml``
(the DP line with 1.2 t and 2.4 t of passengers and 10 s dwells; the three electrified
examples draw 10 kW of auxiliary load, the paper's hybrid none) by SCP and by DP
(:func:`socp.apps.dp.compare`, what ``socp validate-dp ROUTE --vehicle FILE --json``
prints) at ds = 10 m and the DP's default grid; the hybrid also on the built-in ``dp_line``
(the README's block, tests/golden.py). Writes ``bench/results/dp_powertrains.json`` and
prints the README's table.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

from socp.apps.dp import DEFAULT_N_BATTERY, DEFAULT_N_SPEED, compare, warm_up
from socp.cli.options import load_vehicle_option
from socp.model import line_path, load_route

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "results" / "dp_powertrains.json"
PAYLOAD_LINE = ROOT / "tests" / "data" / "dp_payload_line.toml"
VEHICLES = ROOT / "examples" / "vehicles"
# (route file, example bus)
CASES = [
    (line_path("dp_line"), "series_hybrid_bus"),
    (PAYLOAD_LINE, "series_hybrid_bus"),
    (PAYLOAD_LINE, "battery_electric_bus"),
    (PAYLOAD_LINE, "fuel_cell_bus"),
    (PAYLOAD_LINE, "plug_in_bus"),
]


def _fmt(x: float) -> str:
    return f"{x:.4f}" if abs(x) >= 1 else f"{x:.5f}"


def table(rows: list[dict]) -> str:
    lines = ["| route | bus | objective | SCP | DP | gap | own split | stretched | DP grid | DP passes | SCP s | DP s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        dp, what = r["dp"], r["objective"]
        if dp["battery_state"]:
            grid = f"{dp['n_speed']} x {dp['n_battery']} ({dp['battery_step_kj']:.0f} kJ)"
        else:
            grid = f"{dp['n_speed']}, speed only"
        lines.append(
            f"| {r['route_file']} | {r['bus']} | {what['label']} ({what['unit']}) | {_fmt(r['scp']['objective'])} | "
            f"{_fmt(dp['objective'])} | {r['gap_percent']:+.2f} % | {r['gap_own_split_percent']:+.2f} % | "
            f"{r['gap_stretched_percent']:+.2f} % | {grid} | {dp['n_dp_solves']} | {r['scp']['run_time_s']:.2f} | "
            f"{dp['run_time_s']:.1f} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ds", type=float, default=10.0)
    ap.add_argument("--n-speed", type=int, default=DEFAULT_N_SPEED)
    ap.add_argument("--n-battery", type=int, default=DEFAULT_N_BATTERY)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    compile_s = warm_up()
    started = time.strftime("%Y-%m-%d %H:%M")
    load = os.getloadavg()
    rows = []
    for route_file, bus in CASES:
        route = load_route(route_file)
        vehicle = load_vehicle_option(str(VEHICLES / f"{bus}.toml"))
        out = compare(route, vehicle, args.ds, args.n_speed, args.n_battery)
        out.update(route_file=Path(route_file).name, bus=bus,
                   command=f"socp validate-dp {Path(route_file).relative_to(ROOT) if Path(route_file).is_relative_to(ROOT) else Path(route_file).name} "
                           f"--vehicle examples/vehicles/{bus}.toml --json")
        rows.append(out)
        print(f"{Path(route_file).name} {bus}: {out['objective']['label']} SCP {out['scp']['objective']:.6g} "
              f"DP {out['dp']['objective']:.6g} {out['objective']['unit']} gap {out['gap_percent']:+.3f} % "
              f"ok {out['ok']} DP {out['dp']['run_time_s']:.1f} s", flush=True)
    result = {
        "command": "PYTHONPATH=. python bench/dp_powertrains.py",
        "started": started,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load average "
                   f"{', '.join(f'{x:.1f}' for x in load)} at start",
        "numba_compile_s": compile_s,
        "ds_m": args.ds, "n_speed": args.n_speed, "n_battery": args.n_battery,
        "runs": rows,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print()
    print(table(rows))
    print(f"\nwrote {args.out}")


if __name__ == "__main__":
    main()
