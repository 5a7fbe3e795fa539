"""Battery and charger sized together against a 4 x 4 sweep (issue 27), as whole processes.

Run (not part of the test suite; about 10-20 minutes on 2 shared cores):

    python bench/bench_size_day.py

Options: --file (default examples/size_day.toml), --workers (both's, default 2),
--repeats (default 1), --out (default bench/results/size_day.json).

The sizing file's day, bounds and prices, solved two ways, each as its own ``socp`` process
started from this script (start-up, imports and worker pools included):

1. ``socp sweep``: a 4 x 4 grid of ``battery_scale`` x ``charger_kw`` spanning the [size]
   bounds on the same day (every charger of the day at the case's power), ``--workers`` 2;
   each row's total cost per 100 km is its energy cost at the file's prices (the sweep's
   ``[cost]``) plus the battery and charger at the sizing's own cost model; the best grid
   case is the cheapest optimal one;
2. ``socp size --no-plot --workers 2``: the battery scale by cutting planes on the
   sensitivities (the first two sizes, the base and the largest, solved at once on the two
   workers), the charger inside each day's solve.

Each repeat runs size then sweep, and the next in the other order, so that a drift of the
machine's load cancels in the means. The targets: the sizing's total cost at or below the
best grid case, in at most half of the sweep's wall time.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]

from bench_size import write_result  # noqa: E402

from socp.apps.sizing import load_size_file, sizing_problem  # noqa: E402
from socp.apps.sizing.costs import component_costs  # noqa: E402
from socp.model import read_toml  # noqa: E402

POINTS = 4


def _socp(args: list[str]) -> float:
    """Wall time of one ``socp`` process: it must finish with 0, or 2 (a sweep with cases
    that are not optimal: the grid's corner of small batteries and chargers cannot drive the day)."""
    begin = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "socp", *args], stdout=subprocess.DEVNULL)
    if done.returncode not in (0, 2):
        raise SystemExit(f"socp {' '.join(args)} failed with exit status {done.returncode}")
    return time.perf_counter() - begin


def sweep_file(size_file: Path, folder: Path) -> Path:
    """The 4 x 4 sweep of the sizing file's two sizes on its day, at its energy prices."""
    data = read_toml(size_file, "sizing")
    base = size_file.resolve().parent
    grid = {k: [round(float(v), 6) for v in np.linspace(*data["size"][k], POINTS)] for k in ("battery_scale", "charger_kw")}
    energy = {k: v for k, v in data["cost"].items() if k.endswith(("_per_l", "_per_kg", "_per_kwh"))
              and not k.startswith("battery")}
    lines = [f"days = {json.dumps([str(base / d) for d in data['days']])}", f"ds = {data.get('ds', 10.0)}", "",
             "[grid]"] + [f"{k} = {json.dumps(v)}" for k, v in grid.items()] + ["", "[cost]"] + \
        [f"{k} = {v}" for k, v in energy.items()]
    path = folder / "sweep_day.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def grid_best(results_csv: Path, problem) -> dict:
    """The cheapest optimal grid case at the sizing's cost model."""
    import csv

    with open(results_csv, newline="") as f:
        rows = list(csv.DictReader(f))
    best = None
    for r in rows:
        if r["status"] != "optimal":
            continue
        sizes = {"battery_scale": float(r["battery_scale"]), "charger_kw": float(r["charger_kw"])}
        parts = component_costs(problem.vehicle, problem.prices, sizes)
        total = float(r["energy_cost_eur_per_100km"]) + sum(c["cost_eur_per_100km"] for c in parts.values())
        if best is None or total < best["total_cost_eur_per_100km"]:
            best = {"sizes": sizes, "total_cost_eur_per_100km": total}
    return {"best": best, "cases": len(rows), "optimal": sum(r["status"] == "optimal" for r in rows)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--file", default=str(REPO / "examples" / "size_day.toml"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "size_day.json"))
    args = ap.parse_args()
    size_file = Path(args.file)
    problem = sizing_problem(**{k: v for k, v in load_size_file(size_file).items()})
    runs = {"size": [], "sweep": []}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sweep_toml = sweep_file(size_file, tmp)
        for rep in range(args.repeats):
            for what in (("size", "sweep") if rep % 2 == 0 else ("sweep", "size")):
                out = tmp / f"{what}-{rep}"
                if what == "size":
                    wall = _socp(["size", str(size_file), "--out", str(out), "--no-plot", "--quiet", "--workers",
                                  str(args.workers)])
                    d = json.loads((out / "size.json").read_text())
                    runs["size"].append({"wall_s": wall, "sizes": d["sizes"], "evaluations": d["evaluations"],
                                         "scp_iterations": d["scp_iterations"], "method": d["method"],
                                         "total_cost_eur_per_100km": d["cost"]["total_cost_eur_per_100km"]})
                else:
                    wall = _socp(["sweep", str(sweep_toml), "--out", str(out), "--workers", str(args.workers),
                                  "--quiet"])
                    runs["sweep"].append({"wall_s": wall, **grid_best(out / "results.csv", problem)})
                print(f"  {what}: {wall:.1f} s: {json.dumps(runs[what][-1])}", flush=True)
                shutil.rmtree(out, ignore_errors=True)
    size_s = statistics.mean(r["wall_s"] for r in runs["size"])
    sweep_s = statistics.mean(r["wall_s"] for r in runs["sweep"])
    size_cost = runs["size"][-1]["total_cost_eur_per_100km"]
    grid_cost = runs["sweep"][-1]["best"]["total_cost_eur_per_100km"]
    ratio = size_s / sweep_s
    print(f"socp size {size_s:.1f} s, socp sweep (4 x 4, {args.workers} workers) {sweep_s:.1f} s: {ratio:.2f} of "
          f"the sweep's time (target <= 0.5); cost {size_cost:.4f} against the best grid case {grid_cost:.4f} EUR/100 km "
          f"(target: at or below)")
    write_result(args.out, "size_day", " ".join(["python", "bench/bench_size_day.py", *sys.argv[1:]]),
                 runs=runs, size_wall_s=size_s, sweep_wall_s=sweep_s, time_ratio=ratio,
                 size_cost_eur_per_100km=size_cost, grid_best_cost_eur_per_100km=grid_cost,
                 targets_met={"time": ratio <= 0.5, "cost": size_cost <= grid_cost})
    return 0


if __name__ == "__main__":
    sys.exit(main())
