"""A sizing loop through the Python API: ``solver.set_vehicle(bus); solver.run()``.

Run (not part of the test suite; about a minute on a shared machine):

    python bench/bench_sizing_loop.py

Options: --scales (default 12 battery scales 0.6-5), --ds (default 10), --repeats (default 2),
--out (default bench/results/sizing_loop.json).

The line: the built-in line's first 12 intervals (0-10 770 m, its limits and grade there).
Three ways side by side in one process, in the order warm, cold, fresh, then the reverse
(``--repeats`` times), so that a drift of the machine's load cancels in the means:

- warm: ``solver.set_vehicle(bus); solver.run()``, each run from the last optimum (the
  default since issue 28);
- cold: ``solver.set_vehicle(bus, v_ref=None); solver.run()``, each run from the automatic
  reference (what the loop did before);
- fresh: ``socp.solve(route, bus, ds)`` per case.

Reported per way: milliseconds per case (the loop's wall time over the scales, the first
assembly excluded for warm and cold; and its CPU time, less sensitive to a shared machine), SCP iterations per case, and the largest relative
difference of the fuel from the cold loop's. Target (issue 28): at most 200 ms a case.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def twelve_interval_line():
    """The built-in line cut after its 13th stop (12 intervals, 10.77 km)."""
    import socp
    from socp.model import route_from_mapping
    from socp.model import read_toml

    data = read_toml(REPO / "model" / "lines" / "example_line.toml", "route")
    stops = data["stops"][:13]
    end = stops[-1]["position_m"]
    limit = data["speed_limit"]
    keep = [i for i, s in enumerate(limit["position_m"]) if s < end]
    grade = data["grade"]
    last = next(i for i, s in enumerate(grade["position_m"]) if s >= end)
    route = {"name": "Example line, 12 intervals", "stops": stops,
             "speed_limit": {"position_m": [limit["position_m"][i] for i in keep], "kmh": [limit["kmh"][i] for i in keep]},
             "grade": {"position_m": grade["position_m"][: last + 1], "percent": grade["percent"][: last + 1]}}
    del socp
    return route_from_mapping(route, "12-interval line")


def loop(route, buses, ds: float, how: str) -> dict:
    import socp
    from socp import ScpSolver, make_grid

    fuels, iterations = [], []
    cpu = time.process_time()
    if how == "fresh":
        begin = time.perf_counter()
        for bus in buses:
            r = socp.solve(route, bus, ds)
            fuels.append(r.summary(reference=False)["fuel_mj"] if r.ok else float("nan"))
            iterations.append(r.iterations)
        wall, cpu = time.perf_counter() - begin, time.process_time() - cpu
    else:
        solver = ScpSolver(make_grid(route, ds), socp.Vehicle())
        solver.run()  # the loop starts from a solved solver (not timed)
        begin, cpu = time.perf_counter(), time.process_time()
        for bus in buses:
            if how == "warm":
                solver.set_vehicle(bus)
            else:
                solver.set_vehicle(bus, v_ref=None)
            r = solver.run()
            fuels.append(r.summary(reference=False)["fuel_mj"] if r.ok else float("nan"))
            iterations.append(r.iterations)
        wall, cpu = time.perf_counter() - begin, time.process_time() - cpu
    return {"ms_per_case": 1e3 * wall / len(buses), "cpu_ms_per_case": 1e3 * cpu / len(buses),
            "iterations": iterations, "fuel_mj": fuels}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scales", default=",".join(f"{x:.3g}" for x in np.linspace(0.6, 5.0, 12)))
    ap.add_argument("--ds", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "sizing_loop.json"))
    args = ap.parse_args(argv)
    import socp

    route = twelve_interval_line()
    scales = [float(s) for s in args.scales.split(",")]
    base = socp.Vehicle()
    buses = [base.resized(battery_scale=x) for x in scales]
    runs: dict[str, list[dict]] = {"warm": [], "cold": [], "fresh": []}
    order = ["warm", "cold", "fresh"]
    for rep in range(args.repeats):
        for how in (order if rep % 2 == 0 else order[::-1]):
            runs[how].append(loop(route, buses, args.ds, how))
            print(f"{how:5s} repeat {rep + 1}: {runs[how][-1]['ms_per_case']:.0f} ms a case, "
                  f"iterations {runs[how][-1]['iterations']}", flush=True)
    cold_fuel = np.array(runs["cold"][0]["fuel_mj"])
    out = {"command": "python bench/bench_sizing_loop.py " + " ".join(argv or sys.argv[1:]),
           "machine": platform.platform(), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "route": route.name, "ds_m": args.ds, "battery_scales": scales}
    for how, rs in runs.items():
        fuel = np.array(rs[0]["fuel_mj"])
        out[how] = {"ms_per_case_mean": statistics.mean(r["ms_per_case"] for r in rs),
                    "ms_per_case": [r["ms_per_case"] for r in rs],
                    "cpu_ms_per_case_mean": statistics.mean(r["cpu_ms_per_case"] for r in rs),
                    "iterations_mean": float(np.mean(rs[0]["iterations"])),
                    "fuel_max_rel_diff_vs_cold": float(np.nanmax(np.abs(fuel - cold_fuel) / cold_fuel))}
        print(f"{how:5s}: {out[how]['ms_per_case_mean']:.0f} ms a case ({out[how]['cpu_ms_per_case_mean']:.0f} ms CPU), "
              f"{out[how]['iterations_mean']:.2f} "
              f"iterations, fuel within {out[how]['fuel_max_rel_diff_vs_cold']:.1e} of cold")
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
