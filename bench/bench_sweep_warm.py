"""Warm-started sweeps against cold ones: cases per second on the README's sweep.

Run (not part of the test suite; about 1-2 minutes on 2 cores):

    python bench/bench_sweep_warm.py

Options: --file (default examples/sweep.toml), --workers (default "0,2": in this process and
on 2 processes), --repeats (default 2), --out (default bench/results/sweep_warm.json),
--wait-idle S.

Each sweep of the file runs whole (``socp.sweep``, pool start included) with warm starts
(the default: a case starts from the nearest finished case's optimum in its worker; in
this process the cache is cleared before each run, so no case starts from its own earlier
optimum) and cold (``run_case(task, warm=False)``: every case from the automatic reference), in the
order warm, cold, cold, warm, ... per worker count, so that a drift of the machine's load
cancels in the means. Cases per second count every case (infeasible ones included, as a
user sees them); the steady rate leaves out the time to each worker's first row. Fuels
of warm and cold are compared case by case. Target (issue 16): 1.5x the cold rate.
"""

from __future__ import annotations

import argparse
import functools
import os
import statistics
import sys
import time

from bench_size import common_options, repo_path, write_result  
from bench_sweep import Phase, other_load, wait_idle  

from socp.apps.sweep import load_sweep_file, run_case, sweep  
from socp.apps.sweep.worker import clear_cache  

COLD = functools.partial(run_case, warm=False)


def one_sweep(spec: dict, workers: int, warm: bool) -> dict:
    stamps: list[float] = []
    clear_cache()  # in this process, no warm start from an earlier run's identical case
    with Phase() as ph:
        t0 = time.perf_counter()
        rows = sweep(**{**spec, "workers": workers}, frame=False, _runner=None if warm else COLD,
                     on_row=lambda r: stamps.append(time.perf_counter() - t0))
    n = len(rows)
    k = max(1, min(workers, n - 1))
    cpu = sum(r["cpu_time_s"] or 0.0 for r in rows) if workers else 0.0  # in this process: Phase counts it
    out = {"warm": warm, "workers": workers, "cases": n, "wall_s": ph.wall_s, "cases_per_s": n / ph.wall_s,
           "steady_cases_per_s": (n - k) / (stamps[-1] - stamps[k - 1]),
           "optimal": sum(r["status"] == "optimal" for r in rows),
           "scp_iterations": sum(r["iterations"] or 0 for r in rows),
           "other_processes_cores": ph.other_cores(cpu),
           "fuel_mj": {r["case_id"]: r["fuel_mj"] for r in rows if r["status"] == "optimal"}}
    print(f"  {'warm' if warm else 'cold'}, {workers} worker(s): {n} cases in {ph.wall_s:.2f} s = "
          f"{out['cases_per_s']:.2f} cases/s (steady {out['steady_cases_per_s']:.2f}/s), {out['scp_iterations']} SCP "
          f"iterations; other processes used {out['other_processes_cores'] or 0:.2f} cores", flush=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    common_options(ap, "sweep.toml", "sweep_warm.json")
    ap.add_argument("--workers", default="0,2")
    args = ap.parse_args()
    idle_load, waited = wait_idle(args.wait_idle) if args.wait_idle > 0 else (other_load(), 0.0)
    spec = load_sweep_file(args.file)
    spec.pop("workers", None)
    print(f"Warm-start benchmark: {args.file}, {os.cpu_count()} CPUs; other processes use {idle_load or 0:.2f} cores "
          f"(waited {waited:.0f} s)", flush=True)
    runs, summary = [], {}
    for workers in (int(w) for w in args.workers.split(",")):
        mine = []
        for i in range(args.repeats):
            for warm in ((True, False) if i % 2 == 0 else (False, True)):
                mine.append(one_sweep(spec, workers, warm))
        cold_fuel = next(r["fuel_mj"] for r in mine if not r["warm"])
        fuel_diff = max(abs(f - cold_fuel[cid]) / cold_fuel[cid] for r in mine for cid, f in r["fuel_mj"].items())
        mean = {flag: {key: statistics.mean(r[key] for r in mine if r["warm"] == flag)
                       for key in ("cases_per_s", "steady_cases_per_s", "scp_iterations")} for flag in (True, False)}
        summary[str(workers)] = {
            "warm": mean[True], "cold": mean[False],
            "ratio_cases_per_s": mean[True]["cases_per_s"] / mean[False]["cases_per_s"],
            "ratio_steady_cases_per_s": mean[True]["steady_cases_per_s"] / mean[False]["steady_cases_per_s"],
            "max_rel_fuel_difference": fuel_diff,
        }
        s = summary[str(workers)]
        print(f"  {workers} worker(s): warm {s['ratio_cases_per_s']:.2f}x the cold cases/s (steady "
              f"{s['ratio_steady_cases_per_s']:.2f}x; target 1.5x), SCP iterations {mean[True]['scp_iterations']:.0f} "
              f"vs {mean[False]['scp_iterations']:.0f}, fuels agree to {fuel_diff:.1e}", flush=True)
        for r in mine:
            r.pop("fuel_mj")
        runs += mine
    write_result(args.out, "warm-started sweep cases per second against cold", "python bench/bench_sweep_warm.py",
                 file=repo_path(args.file), other_processes_cores_at_start=idle_load, waited_for_idle_s=waited,
                 runs=runs, summary=summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
