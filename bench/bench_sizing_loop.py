"""A sizing loop through the Python API: ``solver.set_vehicle(bus); solver.run()``.

Run (not part of the test suite; about a minute on a shared machine):

    python bench/bench_sizing_loop.py

Options: --scales (default 12 battery scales 0.6-5), --ds (default 10), --repeats (default 2),
--ways (default warm,cold,fresh), --out (default bench/results/sizing_loop.json), --versus SITE:
also the warm loop of another commit, installed with ``pip install --no-deps --target SITE
CHECKOUT`` (e.g. of ``git worktree add /tmp/base454 454fa65``), and of this checkout's
installed socp, each as a whole process, alternating (``versus`` in the JSON).

The line: the built-in line's first 12 intervals (0-10 770 m, its limits and grade there).
Three ways side by side in one process, in the order warm, cold, fresh, then the reverse
(``--repeats`` times), so that a drift of the machine's load cancels in the means:

- warm: ``solver.set_vehicle(bus); solver.run()``, each run from the verified optimum of
  the nearest vehicle solved so far (the default since issue 28: in this loop the last
  one, and for scale 1 the loop's own start, solved before the loop), or from the secant
  through the two nearest where the step before bore it out (``socp/core/optima.py``;
  ``starts`` in the JSON says which: own, nearest, extrapolated);
- cold: ``solver.set_vehicle(bus, v_ref=None); solver.run()``, each run from the automatic
  reference (what the loop did before);
- fresh: ``socp.solve(route, bus, ds)`` per case.

Reported per way: milliseconds per case (the loop's wall time over the scales, the first
assembly excluded for warm and cold; and its CPU time, less sensitive to a shared machine),
SCP iterations per case, Clarabel's interior-point iterations per case (nine tenths of the
time, and independent of the machine's load), and the largest relative difference of the
fuel from the fresh solves'; beside the means, the least of the repeats (on a shared machine
the repeat least disturbed by the load). Target (issue 28): at most 200 ms a case.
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

    fuels, iterations, ipm, starts = [], [], [], []
    cpu = time.process_time()
    if how == "fresh":
        begin = time.perf_counter()
        for bus in buses:
            r = socp.solve(route, bus, ds)
            fuels.append(r.summary(reference=False)["fuel_mj"] if r.ok else float("nan"))
            iterations.append(r.iterations)
            ipm.append(sum(h.ipm_iterations for h in r.history))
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
            starts.append(getattr(solver, "start_kind", ""))  # "" before issue 28's extrapolated starts
            r = solver.run()
            fuels.append(r.summary(reference=False)["fuel_mj"] if r.ok else float("nan"))
            iterations.append(r.iterations)
            ipm.append(sum(h.ipm_iterations for h in r.history))
        wall, cpu = time.perf_counter() - begin, time.process_time() - cpu
    return {"ms_per_case": 1e3 * wall / len(buses), "cpu_ms_per_case": 1e3 * cpu / len(buses),
            "iterations": iterations, "ipm_iterations": ipm, "fuel_mj": fuels, "starts": starts}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scales", default=",".join(f"{x:.3g}" for x in np.linspace(0.6, 5.0, 12)))
    ap.add_argument("--ds", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--ways", default="warm,cold,fresh", help="which of warm, cold, fresh (comma-separated)")
    ap.add_argument("--versus", metavar="SITE", help="also time the warm loop of the socp installed in SITE "
                    "(pip install --no-deps --target SITE CHECKOUT), each version a whole process, alternating")
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "sizing_loop.json"))
    args = ap.parse_args(argv)
    import socp

    route = twelve_interval_line()
    scales = [float(s) for s in args.scales.split(",")]
    base = socp.Vehicle()
    buses = [base.resized(battery_scale=x) for x in scales]
    order = [w for w in ("warm", "cold", "fresh") if w in args.ways.split(",")]
    runs: dict[str, list[dict]] = {how: [] for how in order}
    for rep in range(args.repeats):
        for how in (order if rep % 2 == 0 else order[::-1]):
            runs[how].append(loop(route, buses, args.ds, how))
            print(f"{how:5s} repeat {rep + 1}: {runs[how][-1]['ms_per_case']:.0f} ms a case, "
                  f"iterations {runs[how][-1]['iterations']}", flush=True)
    against = "fresh" if "fresh" in runs else order[0]
    ref_fuel = np.array(runs[against][0]["fuel_mj"])
    out = {"command": "python bench/bench_sizing_loop.py " + " ".join(argv or sys.argv[1:]),
           "machine": platform.platform(), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "socp": socp.__file__, "route": route.name, "ds_m": args.ds, "battery_scales": scales}
    for how, rs in runs.items():
        fuel = np.array(rs[0]["fuel_mj"])
        out[how] = {"ms_per_case_mean": statistics.mean(r["ms_per_case"] for r in rs),
                    "ms_per_case": [r["ms_per_case"] for r in rs],
                    "ms_per_case_min": min(r["ms_per_case"] for r in rs),  # the least disturbed by the load
                    "cpu_ms_per_case_mean": statistics.mean(r["cpu_ms_per_case"] for r in rs),
                    "cpu_ms_per_case_min": min(r["cpu_ms_per_case"] for r in rs),
                    "iterations_mean": float(np.mean(rs[0]["iterations"])), "iterations": rs[0]["iterations"],
                    "ipm_iterations": rs[0].get("ipm_iterations"), "starts": rs[0].get("starts"),
                    "fuel_mj": rs[0]["fuel_mj"],
                    f"fuel_max_rel_diff_vs_{against}": float(np.nanmax(np.abs(fuel - ref_fuel) / ref_fuel))}
        print(f"{how:5s}: {out[how]['ms_per_case_mean']:.0f} ms a case ({out[how]['cpu_ms_per_case_mean']:.0f} ms CPU; "
              f"least {out[how]['ms_per_case_min']:.0f} ms, {out[how]['cpu_ms_per_case_min']:.0f} ms CPU), "
              f"{out[how]['iterations_mean']:.2f} "
              f"iterations ({sum(out[how]['ipm_iterations'])} interior-point in all), fuel within {out[how][f'fuel_max_rel_diff_vs_{against}']:.1e} of {against}")
    if args.versus:
        out["versus"] = versus(args, Path(args.versus), ref_fuel)
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    return 0


def versus(args, site: Path, ref_fuel: np.ndarray) -> dict:
    """The warm loop of this checkout's installed socp and of the one in ``site``, each in a
    process of its own (whole-process wall time beside the loop's in-process figures),
    alternating ``args.repeats`` times so that a drift of the machine's load cancels."""
    import os
    import subprocess
    import tempfile

    found: dict[str, list[dict]] = {"this": [], "site": []}
    for rep in range(args.repeats):
        for who in (("site", "this") if rep % 2 == 0 else ("this", "site")):
            env = dict(os.environ)
            env.pop("PYTHONPATH", None)
            if who == "site":
                env["PYTHONPATH"] = str(site)
            with tempfile.TemporaryDirectory() as tmp:
                out = Path(tmp) / "loop.json"
                cmd = [sys.executable, str(Path(__file__).resolve()), "--ways", "warm", "--repeats", "1", "--scales", args.scales,
                       "--ds", str(args.ds), "--out", str(out)]
                begin = time.perf_counter()
                subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, cwd=tmp)
                whole = time.perf_counter() - begin
                got = json.loads(out.read_text())
            found[who].append({"process_s": whole, "socp": got["socp"], **got["warm"]})
            print(f"{who:4s} ({got['socp']}) repeat {rep + 1}: {got['warm']['ms_per_case_mean']:.0f} ms a case "
                  f"({got['warm']['cpu_ms_per_case_mean']:.0f} ms CPU, {sum(got['warm']['ipm_iterations'])} interior-point "
                  f"iterations in all), process {whole:.1f} s", flush=True)
    summary = {"site": str(site)}
    for who, rs in found.items():
        fuel = np.array(rs[0]["fuel_mj"])
        summary[who] = {"socp": rs[0]["socp"],
                        "ms_per_case_mean": statistics.mean(r["ms_per_case_mean"] for r in rs),
                        "cpu_ms_per_case_mean": statistics.mean(r["cpu_ms_per_case_mean"] for r in rs),
                        "process_s_mean": statistics.mean(r["process_s"] for r in rs),
                        "ms_per_case_min": min(r["ms_per_case_mean"] for r in rs),
                        "cpu_ms_per_case_min": min(r["cpu_ms_per_case_mean"] for r in rs),
                        "process_s_min": min(r["process_s"] for r in rs),
                        "process_s": [r["process_s"] for r in rs], "iterations": rs[0]["iterations"],
                        "ipm_iterations": rs[0].get("ipm_iterations"),
                        "fuel_max_rel_diff_vs_fresh_here": float(np.nanmax(np.abs(fuel - ref_fuel) / ref_fuel))}
    for key in ("ms_per_case_mean", "cpu_ms_per_case_mean", "process_s_mean", "ms_per_case_min", "cpu_ms_per_case_min",
                "process_s_min"):
        summary[f"{key}_ratio_this_over_site"] = summary["this"][key] / summary["site"][key]
    summary["ipm_iterations_ratio_this_over_site"] = sum(summary["this"]["ipm_iterations"]) / sum(summary["site"]["ipm_iterations"])
    print(f"this over site: {summary['ms_per_case_mean_ratio_this_over_site']:.2f} wall a case, "
          f"{summary['cpu_ms_per_case_mean_ratio_this_over_site']:.2f} CPU a case, "
          f"{summary['process_s_mean_ratio_this_over_site']:.2f} whole process, "
          f"{summary['ipm_iterations_ratio_this_over_site']:.2f} interior-point iterations; the least of the repeats: "
          f"{summary['ms_per_case_min_ratio_this_over_site']:.2f} wall a case, "
          f"{summary['cpu_ms_per_case_min_ratio_this_over_site']:.2f} CPU a case, "
          f"{summary['process_s_min_ratio_this_over_site']:.2f} whole process")
    return summary


if __name__ == "__main__":
    sys.exit(main())
