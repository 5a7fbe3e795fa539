"""Issue 28 at ds = 2 m: this checkout against installed packages on several lines, side by
side in one run, as whole processes (``python -m socp run FILE --ds 2``) and in-process
(``bench_scaling.py --case``: the solve alone, after a warm-up solve at 10 m).

    python bench/lines_2m.py /tmp/lines     # the held-out lines first
    python bench/bench_fine_2m.py --lines /tmp/lines --base ed7e181=/tmp/basee7-site \\
        --base 0959935=/tmp/base09-site --rounds 2 --out bench/results/fine_2m.json

Per line, round and package (the packages' order rotating from round to round): wall and CPU
time of each mode (CPU: the child's user + system time, which a loaded machine inflates much
less than the wall time), fuel, fine solves, and the ratios of each base over this checkout
(least of the rounds).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _env(site):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if site:
        env["PYTHONPATH"] = site
    return env


def whole_process(route: str, site: str | None, ds: float) -> dict:
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "socp", "run", *([] if route == "builtin" else [route]), "--ds", f"{ds:g}",
               "--json", "--quiet", "--no-plot", "--out", out]
        cpu, start = _children_cpu(), time.perf_counter()
        done = subprocess.run(cmd, env=_env(site), cwd=out, capture_output=True, text=True)  # cwd: not the checkout
        wall, cpu = time.perf_counter() - start, _children_cpu() - cpu
    if done.returncode != 0:
        return {"error": done.stderr.strip().splitlines()[-1:]}
    s = json.loads(done.stdout)
    return {"wall_s": wall, "cpu_s": cpu, "fuel_mj": s.get("fuel_mj"), "iterations": s.get("iterations")}


def in_process(route: str, site: str | None, ds: float) -> dict:
    cmd = [sys.executable, str(ROOT / "bench" / "bench_scaling.py"), "--case", "project", route, f"{ds:g}"]
    done = subprocess.run(cmd, env=_env(site), cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        return {"error": done.stderr.strip().splitlines()[-1:]}
    r = json.loads(done.stdout.strip().splitlines()[-1])
    keep = ("nodes", "total_s", "cpu_s", "fuel_mj", "fine_solves", "fine_clarabel_s", "total_over_fine_clarabel",
            "share_coarse_levels", "share_exact_redrive", "ipm_iterations", "scp_iterations_all_levels", "package")
    return {k: r.get(k) for k in keep}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--lines", help="folder of route files (bench/lines_2m.py); the built-in line always")
    ap.add_argument("--base", action="append", default=[], help="LABEL=SITE: a package installed into SITE")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--ds", type=float, default=2.0)
    ap.add_argument("--modes", nargs="+", default=["process", "inprocess"], choices=["process", "inprocess"])
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "fine_2m.json"))
    args = ap.parse_args(argv)
    pkgs = [("this", None)] + [tuple(b.split("=", 1)) for b in args.base]
    routes = ["builtin"] + (sorted(str(p) for p in Path(args.lines).glob("*.toml")) if args.lines else [])
    runs = []
    for route in routes:
        for rnd in range(args.rounds):
            order = pkgs[rnd % len(pkgs):] + pkgs[:rnd % len(pkgs)]
            for label, site in order:
                for mode in args.modes:
                    rec = (whole_process if mode == "process" else in_process)(route, site, args.ds)
                    rec.update(route=Path(route).stem, package=label, mode=mode, round=rnd)
                    runs.append(rec)
                    print(json.dumps(rec), flush=True)
    summary = {}
    for route in routes:
        name = Path(route).stem
        for mode in args.modes:
            best = {}
            for label, _ in pkgs:
                mine = [r for r in runs if r["route"] == name and r["mode"] == mode and r["package"] == label
                        and "error" not in r]
                if mine:
                    key = "wall_s" if mode == "process" else "total_s"
                    best[label] = {"wall_s": min(r[key] for r in mine), "cpu_s": min(r["cpu_s"] for r in mine),
                                   "fuel_mj": mine[0]["fuel_mj"]}
            if "this" in best:
                for label in best:
                    best[label]["wall_ratio_over_this"] = best[label]["wall_s"] / best["this"]["wall_s"]
                    best[label]["cpu_ratio_over_this"] = best[label]["cpu_s"] / best["this"]["cpu_s"]
            summary[f"{name} {mode}"] = best
            print(name, mode, json.dumps(best), flush=True)
    out = {"date": time.strftime("%Y-%m-%d %H:%M"), "command": "python bench/bench_fine_2m.py " + " ".join(argv or sys.argv[1:]),
           "load_average": os.getloadavg(), "summary": summary, "runs": runs}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
