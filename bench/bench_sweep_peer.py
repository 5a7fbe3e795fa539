"""Sweep throughput against the peer (issue 14): cases per second on 2 workers.

    python bench/bench_sweep_peer.py [--workers 2] [--out bench/results/sweep_peer.json]

The same cases (EGU power x battery energy, all feasible) on the bundled Braunschweig cycle
at ds = 10 m: by ``socp.sweep`` (2 worker processes, structure reused between the cases of
a worker, warm starts from the worker's own finished cases) and by the peer
(bench/peer_cvxpy.py: the same discrete problem in CVXPY, built anew per SCP iteration and
case, the cycle's speed as first reference as socp filter uses it), each case of the peer
driven exactly and verified, on a pool of the same 2 processes. Wall time from the first
case to the last, both in this run, back to back.

The peer's pool is started and warmed (imports, CVXPY, one case per worker) before its
clock starts. ``socp.sweep`` makes a new pool per sweep, forked from a forkserver that the
process starts once (with the imports and numba's kernels loaded). Two figures of ours:
``project_s``, a sweep whose process has already started its forkserver (the first timed
sweep did), so that, as for the peer, process start and imports are outside the clock; its
workers are new processes (no solver, warm start or kernel of a worker carries over); and
``project_first_sweep_s``, the first sweep of the process, forkserver start included.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))  # the CVXPY peer; socp itself is the installed package

GRID = {"egu_power_max_kw": [150, 160, 170, 180, 190, 200, 210, 220], "battery_energy_max_kwh": [0.8, 1.2, 2.4, 4.8]}


def _peer_case(params: dict) -> dict:
    warnings.simplefilter("ignore")
    import peer_cvxpy

    import socp
    from socp.apps.sweep.cases import prepare, route_spec
    from socp.core.scp import node_weights

    start = time.perf_counter()
    grid, v_ref = prepare(route_spec("braunschweig"), 10.0)
    veh = socp.vehicle(**params)
    w = node_weights(grid)
    for _ in range(20):
        _, v = peer_cvxpy.PeerProblem(grid, veh, v_ref, "cones").solve()
        delta = np.sum(np.abs(v - v_ref) * w) / grid.length_m
        v_ref = v
        if delta <= 1e-3:
            break
    ev = socp.evaluate_profile(grid, veh, v)
    return {"ok": bool(ev.verified), "fuel_mj": ev.verification.fuel_j / 1e6 if ev.drivable else None,
            "seconds": time.perf_counter() - start}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "sweep_peer.json"))
    args = ap.parse_args()
    import socp
    from socp.apps.sweep import expand_cases

    from socp.apps.sweep.worker import clear_cache

    cases = expand_cases(GRID)
    socp.sweep(cases[:2], ["braunschweig"], ds=10.0, workers=0)  # numba's cache on disk
    clear_cache()  # nothing of that in this process either
    runs = []
    for _ in range(2):  # the first starts the forkserver; the second is timed as the peer is
        start = time.perf_counter()
        table = socp.sweep(cases, ["braunschweig"], ds=10.0, workers=args.workers, frame=False)
        runs.append((time.perf_counter() - start, list(table)))
    (first_s, first_rows), (ours_s, rows) = runs
    for _, r_ in runs:
        assert all(r["verified"] and r["status"] == "optimal" for r in r_), [r["status"] for r in r_]
    with ProcessPoolExecutor(args.workers) as pool:
        list(pool.map(_peer_case, cases[:args.workers]))  # warm each worker: imports, CVXPY
        start = time.perf_counter()
        peer = list(pool.map(_peer_case, cases))
        peer_s = time.perf_counter() - start
    assert all(p["ok"] for p in peer)

    def fuel_diff(rows_: list[dict]) -> float:
        fuel_ours = {tuple(sorted((k, r[k]) for k in GRID)): r["fuel_mj"] for r in rows_}
        return max(abs(p["fuel_mj"] - fuel_ours[tuple(sorted((k, float(c[k])) for k in GRID))]) / p["fuel_mj"]
                   for p, c in zip(peer, cases))

    out = {"machine": platform.platform(), "date": time.strftime("%Y-%m-%d %H:%M"), "cases": len(cases),
           "workers": args.workers, "project_s": ours_s, "peer_s": peer_s,
           "project_cases_per_s": len(cases) / ours_s, "peer_cases_per_s": len(cases) / peer_s,
           "ratio": peer_s / ours_s, "max_fuel_rel_diff": fuel_diff(rows),
           "project_first_sweep_s": first_s, "project_first_sweep_cases_per_s": len(cases) / first_s,
           "ratio_first_sweep": peer_s / first_s, "max_fuel_rel_diff_first_sweep": fuel_diff(first_rows),
           "scp_solves": sum(r["iterations"] for r in rows), "scp_solves_first_sweep": sum(r["iterations"] for r in first_rows)}
    print(json.dumps(out, indent=1))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
