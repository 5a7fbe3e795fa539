"""Sweep benchmarks: throughput with 1 and 2 worker processes, and structure reuse.

Run (not part of the test suite; about 3-5 minutes on 2 cores):

    python bench/bench_sweep.py

Options: --ds (default 10), --workers (default "1,2"), --out (default bench/results/sweep.json),
--wait-idle S (wait up to S seconds for other processes to leave the cores free first).

1. Throughput: a 48-case sweep (battery_energy_max_kwh x egu_power_max_kw, every case
   feasible) on the bundled Braunschweig cycle at ds = 10 m, run by ``socp.sweep`` with a
   pool of 1 and of 2 processes, side by side in this run in the order 1, 2, 2, 1 (so a
   drift of the machine's load cancels in the mean). Wall time includes the pool start;
   the steady rate leaves out the time to the first row of each worker.
2. Reuse: the same 48 cases in this process through the sweep's own case runner
   (``socp.apps.sweep.run_case``), each case solved twice back to back: once by the solver that
   ``ScpSolver.set_vehicle`` moved from the previous vehicle, once by a freshly assembled
   ``ScpSolver`` (which of the two goes first alternates). Paired per case, so both see
   the same machine load.

The machine may be shared: the CPU time other processes took during each phase
(/proc/stat busy time minus this benchmark's own) is recorded next to each figure.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

from socp.model import Vehicle  # noqa: E402
from socp.core.scp import DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS  # noqa: E402
from socp.apps.sweep import Task, case_key, expand_cases, route_spec, run_case, sweep  # noqa: E402

GRID = {
    "battery_energy_max_kwh": [0.3, 0.4, 0.6, 0.8, 1.2, 2.4],
    "egu_power_max_kw": [140, 150, 160, 170, 180, 190, 200, 210],
}
ROUTE = "braunschweig"


def _busy_s() -> float | None:
    """CPU-seconds all cores spent busy since boot (Linux), else None."""
    try:
        fields = [float(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except OSError:
        return None
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0.0)
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


class Phase:
    """Wall time, and CPU time used by other processes, over a block."""

    def __enter__(self):
        self.wall0, self.busy0, self.own0 = time.perf_counter(), _busy_s(), time.process_time()
        return self

    def __exit__(self, *exc):
        self.wall_s = time.perf_counter() - self.wall0
        self.busy_s = None if self.busy0 is None else _busy_s() - self.busy0
        self.own_parent_s = time.process_time() - self.own0

    def other_cores(self, worker_cpu_s: float) -> float | None:
        """Average number of cores busy with other processes during the phase."""
        if self.busy_s is None:
            return None
        return max(0.0, self.busy_s - worker_cpu_s - self.own_parent_s) / self.wall_s


def other_load(window_s: float = 3.0) -> float | None:
    """Cores busy with other processes over a short window (this process sleeps)."""
    b0 = _busy_s()
    if b0 is None:
        return None
    time.sleep(window_s)
    return (_busy_s() - b0) / window_s


def wait_idle(max_s: float, below: float = 0.25) -> tuple[float | None, float]:
    start = time.monotonic()
    load = other_load()
    while load is not None and load > below and time.monotonic() - start < max_s:
        print(f"  other processes use {load:.2f} cores; waiting", flush=True)
        time.sleep(20)
        load = other_load()
    return load, time.monotonic() - start


def throughput(workers: int, ds: float) -> dict:
    stamps: list[float] = []
    with Phase() as ph:
        t0 = time.perf_counter()
        rows = sweep(GRID, [ROUTE], ds=ds, workers=workers, frame=False,
                     on_row=lambda r: stamps.append(time.perf_counter() - t0))
    n = len(rows)
    bad = [r for r in rows if r["status"] != "optimal"]
    cpu = sum(r["cpu_time_s"] or 0.0 for r in rows)
    k = min(workers, n - 1)
    steady = (n - k) / (stamps[-1] - stamps[k - 1]) if n > k else None
    out = {
        "workers": workers, "cases": n, "not_optimal": len(bad), "wall_s": ph.wall_s, "solves_per_s": n / ph.wall_s,
        "steady_solves_per_s": steady, "first_row_s": stamps[0],
        "mean_case_wall_s": statistics.mean(r["solve_time_s"] for r in rows),
        "mean_case_cpu_s": cpu / n, "worker_cpu_s": cpu,
        "other_processes_cores": ph.other_cores(cpu),
        "fuel_mj": [r["fuel_mj"] for r in rows],
    }
    print(f"  {workers} worker(s): {n} cases in {ph.wall_s:.1f} s = {out['solves_per_s']:.3f} solves/s "
          f"(steady {steady:.3f}/s; mean case {out['mean_case_wall_s']:.3f} s wall, {out['mean_case_cpu_s']:.3f} s CPU; "
          f"other processes used {out['other_processes_cores'] or 0:.2f} cores)", flush=True)
    return out


def reuse_paired(ds: float) -> dict:
    spec = route_spec(ROUTE)
    cases = expand_cases(GRID)

    def task(c, reuse):
        return Task(case_key(spec.label, c), spec, tuple(c.items()), ds, Vehicle(), DEFAULT_EPS_MPS,
                    DEFAULT_MAX_ITERATIONS, reuse)

    run_case(task(cases[-1], True))  # warm up: route, numba kernels, and the solver to move from
    pairs = []
    with Phase() as ph:
        for i, c in enumerate(cases):
            order = (True, False) if i % 2 == 0 else (False, True)
            got = {flag: run_case(task(c, flag)) for flag in order}
            assert got[True]["reused"] is True and got[False]["reused"] is False, "reuse flag not honoured"
            pairs.append(got)
    return {"pairs": pairs, "wall_s": ph.wall_s, "other_processes_cores": ph.other_cores(0.0)}


def _stats(values: list[float]) -> dict:
    return {"mean_s": statistics.mean(values), "median_s": statistics.median(values), "n": len(values)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ds", type=float, default=10.0)
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "sweep.json"))
    ap.add_argument("--wait-idle", type=float, default=0.0, metavar="S")
    args = ap.parse_args()
    idle_load, waited = wait_idle(args.wait_idle) if args.wait_idle > 0 else (other_load(), 0.0)
    n_cases = len(GRID["battery_energy_max_kwh"]) * len(GRID["egu_power_max_kw"])
    print(f"Sweep benchmark: {n_cases} cases on '{ROUTE}', ds = {args.ds:g} m, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.2f}; other processes use {idle_load or 0:.2f} cores "
          f"(waited {waited:.0f} s)", flush=True)

    print("Throughput:", flush=True)
    counts = [int(w) for w in args.workers.split(",")]
    runs = [throughput(w, args.ds) for w in counts + counts[::-1]]  # e.g. 1, 2, 2, 1
    fuel_spread = max(abs(a - b) / b for r in runs[1:] for a, b in zip(r["fuel_mj"], runs[0]["fuel_mj"])
                      if a is not None and b is not None)
    for r in runs:
        r.pop("fuel_mj")
    summary = {}
    for w in counts:
        mine = [r for r in runs if r["workers"] == w]
        summary[w] = {key: statistics.mean(r[key] for r in mine) for key in
                      ("solves_per_s", "steady_solves_per_s", "mean_case_wall_s", "mean_case_cpu_s",
                       "other_processes_cores")}
    ratios = {}
    for w in counts[1:]:
        ratios[f"{w}_vs_{counts[0]}"] = {
            "solves_per_s": summary[w]["solves_per_s"] / summary[counts[0]]["solves_per_s"],
            "steady_solves_per_s": summary[w]["steady_solves_per_s"] / summary[counts[0]]["steady_solves_per_s"],
        }
        print(f"  mean of the runs: {w} vs {counts[0]} worker(s): {ratios[f'{w}_vs_{counts[0]}']['solves_per_s']:.2f}x "
              f"(steady {ratios[f'{w}_vs_{counts[0]}']['steady_solves_per_s']:.2f}x; target >= 1.8x on 2 free cores)",
              flush=True)

    print("Structure reuse (this process, each case solved with set_vehicle and fresh, back to back):", flush=True)
    rp = reuse_paired(args.ds)
    pairs = [p for p in rp["pairs"] if p[True]["status"] == "optimal" and p[False]["status"] == "optimal"]
    per = {flag: [p[flag]["solve_time_s"] for p in pairs] for flag in (True, False)}
    asm = {flag: [p[flag]["assembly_time_s"] for p in pairs] for flag in (True, False)}
    diff = [f - r for f, r in zip(per[False], per[True])]
    fuel_diff = max(abs(p[True]["fuel_mj"] - p[False]["fuel_mj"]) / p[False]["fuel_mj"] for p in pairs)
    reuse = {
        "cases": len(rp["pairs"]), "paired_optimal_cases": len(pairs),
        "per_solve_reuse": _stats(per[True]), "per_solve_fresh": _stats(per[False]),
        "assembly_reuse": _stats(asm[True]), "assembly_fresh": _stats(asm[False]),
        "saving_per_solve_mean_s": statistics.mean(diff), "saving_per_solve_median_s": statistics.median(diff),
        "saving_per_solve_rel": statistics.mean(diff) / statistics.mean(per[False]),
        "cases_where_reuse_faster": sum(d > 0 for d in diff),
        "same_scp_iterations": sum(p[True]["iterations"] == p[False]["iterations"] for p in pairs),
        "max_rel_fuel_difference_reuse_vs_fresh": fuel_diff,
        "wall_s": rp["wall_s"], "other_processes_cores": rp["other_processes_cores"],
    }
    print(f"  per solve: {reuse['per_solve_reuse']['mean_s']:.4f} s with set_vehicle, "
          f"{reuse['per_solve_fresh']['mean_s']:.4f} s fresh ScpSolver: saving {1e3 * reuse['saving_per_solve_mean_s']:.1f} ms "
          f"mean, {1e3 * reuse['saving_per_solve_median_s']:.1f} ms median ({100 * reuse['saving_per_solve_rel']:.1f} %), "
          f"reuse faster in {reuse['cases_where_reuse_faster']}/{len(pairs)} cases; assembly "
          f"{1e3 * reuse['assembly_reuse']['mean_s']:.1f} ms vs {1e3 * reuse['assembly_fresh']['mean_s']:.1f} ms; "
          f"fuel agrees to {fuel_diff:.1e}; other processes used {reuse['other_processes_cores'] or 0:.2f} cores",
          flush=True)

    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()
    except OSError:
        commit = None
    result = {
        "benchmark": "socp sweep", "command": "PYTHONPATH=. python bench/bench_sweep.py",
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "commit": commit,
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "python": platform.python_version(),
                    "processor": platform.processor()},
        "route": ROUTE, "ds_m": args.ds, "grid": GRID,
        "other_processes_cores_at_start": idle_load, "waited_for_idle_s": waited,
        "throughput_runs": runs, "throughput_mean": {str(k): v for k, v in summary.items()}, "ratios": ratios,
        "max_rel_fuel_difference_between_runs": fuel_spread, "reuse": reuse,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"Wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
