"""Sweep throughput against the peer (issue 14): cases per second on 2 workers.

    python bench/bench_sweep_peer.py [--cases 16] [--workers 2] [--out bench/results/sweep_peer.json]

The same cases (EGU power x battery energy, all feasible) on the bundled Braunschweig cycle
at ds = 10 m: by ``socp.sweep`` (2 worker processes, structure reused between the cases of
a worker) and by the peer (bench/peer_cvxpy.py: the same discrete problem in CVXPY, built
anew per SCP iteration and case, the cycle's speed as first reference as socp filter uses
it), each case of the peer driven exactly and verified, on a pool of the same 2 processes.
Wall time from the first case to the last, both in this run, back to back.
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

    cases = expand_cases(GRID)
    socp.sweep(cases[:2], ["braunschweig"], ds=10.0, workers=0)  # warm the numba cache
    start = time.perf_counter()
    table = socp.sweep(cases, ["braunschweig"], ds=10.0, workers=args.workers, frame=False)
    ours_s = time.perf_counter() - start
    rows = list(table)
    assert all(r["verified"] for r in rows), [r["status"] for r in rows]
    with ProcessPoolExecutor(args.workers) as pool:
        list(pool.map(_peer_case, cases[:args.workers]))  # warm each worker: imports, CVXPY
        start = time.perf_counter()
        peer = list(pool.map(_peer_case, cases))
        peer_s = time.perf_counter() - start
    assert all(p["ok"] for p in peer)
    fuel_ours = {tuple(sorted((k, r[k]) for k in GRID)): r["fuel_mj"] for r in rows}
    diff = max(abs(p["fuel_mj"] - fuel_ours[tuple(sorted((k, float(c[k])) for k in GRID))]) / p["fuel_mj"]
               for p, c in zip(peer, cases))
    out = {"machine": platform.platform(), "date": time.strftime("%Y-%m-%d %H:%M"), "cases": len(cases),
           "workers": args.workers, "project_s": ours_s, "peer_s": peer_s,
           "project_cases_per_s": len(cases) / ours_s, "peer_cases_per_s": len(cases) / peer_s,
           "ratio": peer_s / ours_s, "max_fuel_rel_diff": diff}
    print(json.dumps(out, indent=1))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
