"""Sizing benchmark: ``socp size`` against a 7 x 5 sweep over the same bounds.

Run (not part of the test suite; about 2-3 minutes on 2 idle cores, each):

    python bench/bench_size.py
    python bench/bench_size.py --process

Options: --file (default examples/size.toml), --workers (default: every core),
--repeats (default 2), --out (default bench/results/size.json, with --process
bench/results/size_process.json), --wait-idle S, --intervals N (--process: default 6),
--no-plot and --base-site DIR (--process, below).

``--process`` (issue 28, item 3): the two as whole ``socp`` processes started from this
script, start-up, imports and worker pools included, on a small line (the built-in line's
first ``--intervals`` intervals, written to a temporary route file) with the bounds and prices
of ``--file``: ``socp size --workers W`` against ``socp sweep --workers W`` of the 7 x 5 grid
spanning the same bounds, its rows costed at the sizing's prices (the sweep's ``[cost]`` for
the energy, the sizing's cost model for the components). Each does its whole default work:
its results and its figures (the sweep always draws two; ``--no-plot`` drops the sizing's
one, as this benchmark did before). ``--base-site DIR``: a third process between them, ``socp
size`` of another commit installed in DIR (``pip install --no-deps --target DIR``), on
PYTHONPATH. The checkout is byte-compiled first, as an install is. Each run's process-tree CPU
time (the sizing's figure process included) is recorded beside its wall time. The target: the
sizing at most half of the sweep's wall time, its cost at or below the best grid case.

The sizing file's routes, bounds and prices, solved two ways on the same worker processes:

1. the sweep: a 7 x 5 grid spanning the bounds (``socp.sweep``, warm-started cases, and
   once more cold, as the sweep was before warm starts), each case's total cost per 100 km
   computed with the sizing's own cost model; the best grid case is the cheapest one at
   which every route is optimal;
2. the sizing: ``socp.size`` (searched on the sensitivities), without the figure's solves.

Each is run ``--repeats`` times, in the order sweep, size, cold sweep, then the reverse,
so that a drift of the machine's load cancels in the means; wall times include starting the worker processes.
The targets (issue 16): the sizing's total cost at or below the best grid case plus
0.1 %, in at most 1/5 of the sweep's time. The CPU time other processes took during each
run (the machine's busy time less this process's and its workers' solves) is recorded
next to it: the machine may be shared.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]

from bench_sweep import Phase, other_load, wait_idle  # noqa: E402

from socp.apps.sizing import load_size_file, size  # noqa: E402
from socp.apps.sizing.costs import component_costs, energy_cost_eur  # noqa: E402
from socp.apps.sizing.spec import sizing_problem  # noqa: E402
from socp.apps.sweep import prepare, run_case, sweep  # noqa: E402
from socp.apps.pool import cores  # noqa: E402
from socp.model import read_toml  # noqa: E402

GRID_POINTS = {"battery_scale": 7, "generator_scale": 5}
COLD = functools.partial(run_case, warm=False)


def common_options(ap: argparse.ArgumentParser, file: str, out: str) -> None:
    """--file, --repeats, --out and --wait-idle of this benchmark and bench_sweep_warm.py."""
    ap.add_argument("--file", default=str(REPO / "examples" / file))
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / out))
    ap.add_argument("--wait-idle", type=float, default=0.0, metavar="S")


def repo_path(path: str) -> str:
    resolved = Path(path).resolve()
    return str(resolved.relative_to(REPO)) if resolved.is_relative_to(REPO) else path


def write_result(out: str, benchmark: str, command: str, **fields) -> None:
    """The results JSON: what ran, when, at which commit, on which machine, then ``fields``."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()
    except OSError:
        commit = None
    result = {"benchmark": benchmark, "command": command, "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
              "commit": commit, "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                                            "python": platform.python_version()}, **fields}
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2) + "\n")
    print(f"Wrote {path}")


def grid_costs(rows: list[dict], problem) -> list[dict]:
    """Each grid case's total cost per 100 km (None unless every route is optimal)."""
    length = {spec.label: prepare(spec, problem.ds)[0].length_m for spec in problem.routes}
    weight = {spec.label: w for spec, w in zip(problem.routes, problem.weights)}
    cases: dict[tuple, dict] = {}
    for r in rows:
        sizes = {k: r[k] for k in problem.sized}
        case = cases.setdefault(tuple(sizes.values()), {"sizes": sizes, "energy": 0.0, "ok": True})
        if r["status"] != "optimal":
            case["ok"] = False
            continue
        vehicle = problem.vehicle.resized(**sizes)
        case["energy"] += weight[r["route"]] * energy_cost_eur({"fuel_mj": r["fuel_mj"]}, vehicle, problem.prices) \
            * 1e5 / length[r["route"]]
    out = []
    for case in cases.values():
        parts = component_costs(problem.vehicle, problem.prices, case["sizes"])
        total = case["energy"] + sum(c["cost_eur_per_100km"] for c in parts.values()) if case["ok"] else None
        out.append({"sizes": case["sizes"], "total_cost_eur_per_100km": total})
    return out


def run_sweep(spec: dict, problem, workers: int, warm: bool = True) -> dict:
    grid = {k: [float(v) for v in np.linspace(*problem.bounds[k], GRID_POINTS[k])] for k in problem.sized}
    with Phase() as ph:
        rows = sweep(grid, spec["routes"], ds=problem.ds, vehicle=problem.vehicle, base_dir=spec["base_dir"],
                     workers=workers, frame=False, _runner=None if warm else COLD)
    cpu = sum(r["cpu_time_s"] or 0.0 for r in rows) if workers else 0.0  # in this process: Phase counts it
    costs = [c for c in grid_costs(rows, problem) if c["total_cost_eur_per_100km"] is not None]
    best = min(costs, key=lambda c: c["total_cost_eur_per_100km"])
    out = {"warm": warm, "wall_s": ph.wall_s, "cases": len(rows), "optimal_cases": sum(r["status"] == "optimal" for r in rows),
           "grid_points_all_routes_optimal": len(costs), "scp_iterations": sum(r["iterations"] or 0 for r in rows),
           "best": best, "other_processes_cores": ph.other_cores(cpu)}
    print(f"  sweep ({'warm' if warm else 'cold'}): {len(rows)} cases in {ph.wall_s:.1f} s; best grid case {best['sizes']}: "
          f"{best['total_cost_eur_per_100km']:.4f} EUR/100 km ({len(costs)} of {len(rows) // len(problem.routes)} "
          f"grid points drive every route); other processes used {out['other_processes_cores'] or 0:.2f} cores",
          flush=True)
    return out


def run_size(spec: dict, workers: int) -> dict:
    with Phase() as ph:
        result = size(**spec, workers=workers)
    cpu = sum(r.get("cpu_time_s", 0.0) for p in result.history for r in p.routes) if workers else 0.0
    d = result.to_dict()
    out = {"wall_s": ph.wall_s, "sizes": d["sizes"], "total_cost_eur_per_100km": d["cost"]["total_cost_eur_per_100km"],
           "cost": d["cost"], "ok": d["ok"], "iterations": d["iterations"], "evaluations": d["evaluations"],
           "solves": d["solves"], "scp_iterations": d["scp_iterations"], "optimiser_message": d["optimiser_message"],
           "other_processes_cores": ph.other_cores(cpu)}
    print(f"  size: {d['sizes']} {out['total_cost_eur_per_100km']:.4f} EUR/100 km in {ph.wall_s:.1f} s "
          f"({d['evaluations']} evaluations, {d['solves']} solves, {d['scp_iterations']} SCP iterations; "
          f"{d['optimiser_message']}); other processes used {out['other_processes_cores'] or 0:.2f} cores", flush=True)
    return out


def socp_process(args: list[str], cwd: Path, env: dict | None = None) -> tuple[float, float | None, float | None]:
    """(wall time, the machine's busy cores over it: this process tree's and every other's,
    the CPU time of the command's process tree: bench_sweep_peer._timed) of one ``socp``
    process run in ``cwd`` (not this checkout, whose ``socp/`` would shadow the ``env``'s
    PYTHONPATH for ``-m``). It must finish with 0, or 2 (a case not optimal: a sweep's
    infeasible corner, as the day's 4 x 4 grid has). A shared
    machine: at 2 busy cores the two runs compete with others, and the wall times say less
    than the CPU times."""
    from bench_sweep import _busy_s
    from bench_sweep_peer import _timed

    busy0 = _busy_s()
    wall, cpu, _ = _timed([sys.executable, "-m", "socp", *args], env=env, cwd=cwd, ok=(0, 2))
    return wall, None if busy0 is None else (_busy_s() - busy0) / wall, cpu


def sweep_file(size_file: Path, folder: Path, points: dict[str, int]) -> Path:
    """The sweep of the sizing file's sizes (``points`` per size, spanning its bounds) on its
    routes or days, at its energy prices."""
    from socp.model import read_toml

    data = read_toml(size_file, "sizing")
    base = size_file.resolve().parent
    grid = {k: [round(float(v), 6) for v in np.linspace(*data["size"][k], n)] for k, n in points.items()}
    energy = {k: v for k, v in data["cost"].items() if k.endswith(("_per_l", "_per_kg", "_per_kwh"))
              and not k.startswith("battery")}
    where = [f"{k} = {json.dumps([str(base / d) if (base / d).exists() else d for d in data[k]])}"
             for k in ("routes", "days") if k in data]
    lines = where + [f"ds = {data.get('ds', 10.0)}", "", "[grid]"] + [f"{k} = {json.dumps(v)}" for k, v in grid.items()] \
        + ["", "[cost]"] + [f"{k} = {v}" for k, v in energy.items()]
    if "vehicle" in data:
        raise SystemExit(f"{size_file}: a sizing file with a vehicle is not supported here")
    path = folder / "sweep.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def grid_best(results_csv: Path, problem) -> dict:
    """The cheapest grid case (every route optimal) at the sizing's cost model: the rows'
    energy cost (weighted over the routes) plus the components'."""
    import csv

    with open(results_csv, newline="") as f:
        rows = list(csv.DictReader(f))
    weight = {spec.label: w for spec, w in zip(problem.routes, problem.weights)}
    cases: dict[tuple, dict] = {}
    keys = list(problem.bounds)
    for r in rows:
        sizes = {k: float(r[k]) for k in keys}
        case = cases.setdefault(tuple(sizes.values()), {"sizes": sizes, "energy": 0.0, "ok": True})
        if r["status"] != "optimal":
            case["ok"] = False
        else:
            w = weight[r["route"]] if len(weight) > 1 else 1.0  # one route: its label may be written otherwise
            case["energy"] += w * float(r["energy_cost_eur_per_100km"])
    best = None
    for case in cases.values():
        if not case["ok"]:
            continue
        parts = component_costs(problem.vehicle, problem.prices, case["sizes"])
        total = case["energy"] + sum(c["cost_eur_per_100km"] for c in parts.values())
        if best is None or total < best["total_cost_eur_per_100km"]:
            best = {"sizes": case["sizes"], "total_cost_eur_per_100km": total}
    return {"best": best, "cases": len(rows), "optimal": sum(r["status"] == "optimal" for r in rows)}


def short_line(folder: Path, intervals: int) -> Path:
    """The built-in line's first ``intervals`` intervals as a route file (its limits and grade
    up to the last stop kept)."""
    import tomllib

    data = tomllib.loads((REPO / "model" / "lines" / "example_line.toml").read_text())
    stops = data["stops"][:intervals + 1]
    end = stops[-1]["position_m"]
    limit = [(p, v) for p, v in zip(data["speed_limit"]["position_m"], data["speed_limit"]["kmh"]) if p < end]
    grade = list(zip(data["grade"]["position_m"], data["grade"]["percent"]))
    grade = grade[:next(i for i, (p, _) in enumerate(grade) if p >= end) + 1]
    lines = [f'name = "Example line, first {intervals} intervals"', ""]
    for stop in stops:
        lines += ["[[stops]]"] + [f"{k} = {v}" for k, v in stop.items()] + [""]
    for table, pairs, unit in (("speed_limit", limit, "kmh"), ("grade", grade, "percent")):
        lines += [f"[{table}]", f"position_m = {[p for p, _ in pairs]}", f"{unit} = {[v for _, v in pairs]}", ""]
    path = folder / f"line{intervals}.toml"
    path.write_text("\n".join(lines))
    return path


def compare_processes(size_file: Path, workers: int, repeats: int, points: dict[str, int], tmp: Path,
                      plot: bool = True, base_site: str | None = None) -> dict:
    """``socp size`` and ``socp sweep`` of ``points`` over its bounds, as whole processes, in
    alternating order (a drift of the machine's load cancels in the means); ``plot``: the
    sizing draws its figure as the sweep draws its own (both do their whole default work);
    ``base_site``: also ``socp size`` of the install in that folder (another commit), between
    the two."""
    problem = sizing_problem(**load_size_file(size_file))
    sweep_toml = sweep_file(size_file, tmp, points)
    runs = {"size": [], "sweep": []}
    kinds = ["size", "sweep"]
    if base_site:
        runs["base_size"] = []
        kinds.insert(1, "base_size")
        base_env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [base_site, os.environ.get("PYTHONPATH")]))}
    size_args = ["--quiet", "--workers", str(workers)] + ([] if plot else ["--no-plot"])
    for rep in range(repeats):
        for what in (kinds if rep % 2 == 0 else kinds[::-1]):
            out = tmp / f"{what}-{rep}"
            if what != "sweep":
                wall, busy, cpu = socp_process(["size", str(size_file), "--out", str(out), *size_args], tmp,
                                               env=base_env if what == "base_size" else None)
                d = json.loads((out / "size.json").read_text())
                runs[what].append({"wall_s": wall, "process_tree_cpu_s": cpu, "machine_busy_cores": busy,
                                   "sizes": d["sizes"], "evaluations": d["evaluations"],
                                   "scp_iterations": d["scp_iterations"], "method": d["method"],
                                   "optimiser_message": d["optimiser_message"],
                                   "figure": (out / "size_cost.png").exists(),
                                   "total_cost_eur_per_100km": d["cost"]["total_cost_eur_per_100km"]})
            else:
                wall, busy, cpu = socp_process(["sweep", str(sweep_toml), "--out", str(out), "--workers", str(workers),
                                                "--quiet"], tmp)
                runs["sweep"].append({"wall_s": wall, "process_tree_cpu_s": cpu, "machine_busy_cores": busy,
                                      "figures": sorted(p.name for p in out.glob("*.png")),
                                      **grid_best(out / "results.csv", problem)})
            print(f"  {what}: {wall:.2f} s: {json.dumps(runs[what][-1])}", flush=True)
            shutil.rmtree(out, ignore_errors=True)
    mean = {k: statistics.mean(r["wall_s"] for r in v) for k, v in runs.items()}
    size_cost = max(r["total_cost_eur_per_100km"] for r in runs["size"])
    grid_cost = min(r["best"]["total_cost_eur_per_100km"] for r in runs["sweep"])
    out = {"size_args": size_args, "runs": runs, "size_wall_s": mean["size"], "sweep_wall_s": mean["sweep"],
           "time_ratio": mean["size"] / mean["sweep"], "size_cost_eur_per_100km": size_cost,
           "grid_best_cost_eur_per_100km": grid_cost,
           **{f"{k}_process_tree_cpu_s": statistics.mean(r["process_tree_cpu_s"] or 0.0 for r in v)
              for k, v in runs.items()}}
    if base_site:
        out.update(base_site=base_site, base_size_wall_s=mean["base_size"],
                   base_time_ratio=mean["base_size"] / mean["sweep"],
                   base_size_cost_eur_per_100km=max(r["total_cost_eur_per_100km"] for r in runs["base_size"]))
    return out


def byte_compile() -> bool:
    """The checkout's packages byte-compiled, as an installed package is (pip compiles at
    install): under PYTHONDONTWRITEBYTECODE an editable checkout has no .pyc, and every
    process (the sweep's forkserver too) compiles the package's sources again (0.13-0.18 s
    of a sizing's CPU). True if they were compiled."""
    import compileall

    return all(compileall.compile_dir(REPO / d, quiet=2) for d in ("socp", "model", "assemble"))


def process_main(args) -> int:
    """``--process``: the sizing file's bounds and prices on a short line, as whole processes."""
    compiled = byte_compile()
    idle_load, waited = wait_idle(args.wait_idle) if args.wait_idle > 0 else (other_load(), 0.0)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        line = short_line(tmp, args.intervals)
        spec = read_toml(Path(args.file), "sizing")
        body = [f"routes = [{json.dumps(str(line))}]", f"ds = {spec.get('ds', 10.0)}", "", "[size]"] + \
            [f"{k} = {json.dumps(v)}" for k, v in spec["size"].items()] + ["", "[cost]"] + \
            [f"{k} = {v}" for k, v in spec["cost"].items()]
        size_file = tmp / "size.toml"
        size_file.write_text("\n".join(body) + "\n")
        print(f"Sizing against a {' x '.join(map(str, GRID_POINTS.values()))} sweep as whole processes: the built-in "
              f"line's first {args.intervals} intervals, bounds and prices of {repo_path(args.file)}, {args.workers} "
              f"workers", flush=True)
        got = compare_processes(size_file, args.workers, args.repeats, GRID_POINTS, tmp, plot=not args.no_plot,
                                base_site=args.base_site)
    ratio = got["time_ratio"]
    met = {"time": ratio <= 0.5, "cost": got["size_cost_eur_per_100km"] <= got["grid_best_cost_eur_per_100km"]}
    print(f"socp size {got['size_wall_s']:.2f} s, socp sweep ({got['runs']['sweep'][0]['cases']} cases, {args.workers} "
          f"workers) {got['sweep_wall_s']:.2f} s: {ratio:.2f} of the sweep's time (target <= 0.5); cost "
          f"{got['size_cost_eur_per_100km']:.4f} against the best grid case {got['grid_best_cost_eur_per_100km']:.4f} "
          f"EUR/100 km (target: at or below); process-tree CPU {got['size_process_tree_cpu_s']:.2f} s against "
          f"{got['sweep_process_tree_cpu_s']:.2f} s; other processes used {idle_load or 0:.2f} cores at the start")
    if args.base_site:
        print(f"socp size of {args.base_site}: {got['base_size_wall_s']:.2f} s, {got['base_time_ratio']:.2f} of the "
              f"sweep's time, process-tree CPU {got['base_size_process_tree_cpu_s']:.2f} s, cost "
              f"{got['base_size_cost_eur_per_100km']:.6f} (this commit's {got['size_cost_eur_per_100km']:.6f})")
    write_result(args.out or str(REPO / "bench" / "results" / "size_process.json"), "socp size against a 7 x 5 "
                 "sweep, whole processes", " ".join(["python", "bench/bench_size.py", *sys.argv[1:]]),
                 file=repo_path(args.file), intervals=args.intervals, workers=args.workers, grid_points=GRID_POINTS,
                 other_processes_cores_at_start=idle_load, waited_for_idle_s=waited, byte_compiled=compiled,
                 **got, targets_met=met)
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    common_options(ap, "size.toml", "size.json")
    ap.add_argument("--workers", type=int, default=cores())
    ap.add_argument("--process", action="store_true", help="whole processes on a short line (module docstring)")
    ap.add_argument("--intervals", type=int, default=6)
    ap.add_argument("--no-plot", action="store_true",
                    help="--process: socp size without its figure (the sweep draws its own regardless)")
    ap.add_argument("--base-site", metavar="DIR",
                    help="--process: also socp size of another commit's install in DIR (pip install --target), "
                         "side by side")
    args = ap.parse_args()
    if args.process:
        if args.out == str(REPO / "bench" / "results" / "size.json"):
            args.out = None
        return process_main(args)
    idle_load, waited = wait_idle(args.wait_idle) if args.wait_idle > 0 else (other_load(), 0.0)
    spec = load_size_file(args.file)
    problem = sizing_problem(**spec)
    print(f"Sizing benchmark: {args.file}, {len(problem.routes)} routes, bounds {problem.bounds}, {args.workers} "
          f"workers, {os.cpu_count()} CPUs; other processes use {idle_load or 0:.2f} cores (waited {waited:.0f} s)",
          flush=True)
    sweeps, sizes = [], []
    for i in range(args.repeats):
        order = ("sweep", "size", "cold sweep") if i % 2 == 0 else ("cold sweep", "size", "sweep")
        for what in order:
            if what == "size":
                sizes.append(run_size(spec, args.workers))
            else:
                sweeps.append(run_sweep(spec, problem, args.workers, warm=what == "sweep"))
    sweep_s = statistics.mean(s["wall_s"] for s in sweeps if s["warm"])
    cold_s = statistics.mean(s["wall_s"] for s in sweeps if not s["warm"])
    size_s = statistics.mean(s["wall_s"] for s in sizes)
    best_grid = min(s["best"]["total_cost_eur_per_100km"] for s in sweeps)
    worst_size = max(s["total_cost_eur_per_100km"] for s in sizes)
    ratios = {"time_size_over_sweep": size_s / sweep_s, "time_size_over_cold_sweep": size_s / cold_s,
              "cost_size_over_best_grid": worst_size / best_grid,
              "cost_target_met": worst_size <= best_grid * 1.001, "time_target_met": size_s <= sweep_s / 5}
    print(f"  mean: sweep {sweep_s:.1f} s (cold {cold_s:.1f} s), size {size_s:.1f} s: size takes "
          f"{ratios['time_size_over_sweep']:.3f} of the sweep's time ({ratios['time_size_over_cold_sweep']:.3f} of the "
          f"cold sweep's) (target <= 0.2: {'met' if ratios['time_target_met'] else 'NOT met'}); its cost is "
          f"{100 * (ratios['cost_size_over_best_grid'] - 1):+.3f} % against the best grid case (target <= +0.1 %: "
          f"{'met' if ratios['cost_target_met'] else 'NOT met'})", flush=True)
    write_result(args.out, "socp size against a 7 x 5 sweep", "python bench/bench_size.py",
                 file=repo_path(args.file), workers=args.workers, grid_points=GRID_POINTS,
                 other_processes_cores_at_start=idle_load, waited_for_idle_s=waited, sweeps=sweeps, sizes=sizes,
                 mean_sweep_s=sweep_s, mean_cold_sweep_s=cold_s, mean_size_s=size_s, ratios=ratios)
    return 0


if __name__ == "__main__":
    sys.exit(main())
