"""How near a sizing loop's starts are to each case's optimum, against eq. (25)'s eps.

Run (not part of the test suite; about a minute):

    python bench/sizing_loop_starts.py

The loop of ``bench_sizing_loop.py`` (12 battery scales 0.6-5 on the 12-interval line at
ds 10 m, after scale 1). Each case's SCP fixed point is solved to eps = 1e-6 m/s first; then,
per case, eq. (25)'s measure (mean |v_start - v*| over the route) of the starts a loop could
take: the nearest vehicle's optimum, the secant through the two nearest (the sweep's
extrapolated start, ``apps/sweep/worker.py``), half of that step, and ``set_vehicle``'s own
choice (``Optima.start``: the secant in log sizes where the step before bore it out, else
the nearest; which one in ``set_vehicle_start``); and the
first SCP step from the nearest optimum: its delta and how far its solution still is from
v* (the contraction). A case needs one solve only where its start is within eps (a first
solve's delta is about its start's distance), two where the first solution is.

Options: --ds (default 10), --out (default bench/results/sizing_loop_starts.json).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sizing_loop import REPO, twelve_interval_line  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ds", type=float, default=10.0)
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "sizing_loop_starts.json"))
    args = ap.parse_args(argv)
    import socp
    from socp import ScpSolver, make_grid
    from socp.core.optima import Optima

    grid = make_grid(twelve_interval_line(), args.ds)
    weights = grid.node_weights_m / grid.length_m

    def distance(a, b) -> float:
        return float(np.sum(np.abs(a - b) * weights))

    base = socp.Vehicle()
    order = [1.0] + [float(x) for x in np.linspace(0.6, 5.0, 12)]  # the loop, after its start
    solver = ScpSolver(grid, base)
    exact: dict[float, np.ndarray] = {}
    for scale in dict.fromkeys(order):
        solver.set_vehicle(base.resized(battery_scale=scale), v_ref=exact.get(1.0))
        result = solver.run(eps_mps=1e-6, max_iterations=60)
        if not result.ok:
            raise SystemExit(f"scale {scale}: {result.status}")
        exact[scale] = result.speed_mps.copy()
    rows, seen = [], [1.0]
    store = Optima()  # what set_vehicle chooses from (socp/core/optima.py), filled as the loop goes
    store.add(base.resized(battery_scale=1.0), exact[1.0])
    for scale in order[1:]:
        if scale in seen:  # a revisit starts at its own optimum
            seen.remove(scale)
            seen.append(scale)
            store.add(base.resized(battery_scale=scale), exact[scale])
            continue
        near = sorted(seen, key=lambda s: (abs(s - scale), -seen.index(s)))
        x0 = near[0]
        row = {"battery_scale": scale, "nearest": x0, "from_nearest_mps": distance(exact[x0], exact[scale])}
        if len(near) > 1:
            x1 = near[1]
            t = (scale - x0) / (x0 - x1)
            step = t * (exact[x0] - exact[x1])
            for name, f in (("secant", 1.0), ("half_secant", 0.5)):
                start = np.clip(exact[x0] + f * step, grid.v_min_mps, grid.v_max_mps)
                row[f"from_{name}_mps"] = distance(start, exact[scale])
        chosen, kind = store.start(base.resized(battery_scale=scale), grid.v_min_mps, grid.v_max_mps)
        row["set_vehicle_start"], row["from_set_vehicle_start_mps"] = kind, distance(chosen, exact[scale])
        store.add(base.resized(battery_scale=scale), exact[scale])
        probe = ScpSolver(grid, base.resized(battery_scale=scale), v_ref=exact[x0])
        sol, v1 = probe.solve_convex()  # one tight solve from the nearest optimum
        row["first_delta_mps"] = distance(v1, exact[x0])
        row["first_solution_from_optimum_mps"] = distance(v1, exact[scale])
        row["contraction"] = row["first_solution_from_optimum_mps"] / row["from_nearest_mps"]
        row["ipm_iterations"] = sol.ipm_iterations
        rows.append(row)
        seen.append(scale)
    from socp.defaults import DEFAULT_EPS_MPS as eps
    print(f"eps = {eps:g} m/s; mean |start - v*| (m/s)")
    print("scale  nearest  secant  half-secant  set_vehicle's start  first solution  contraction")
    for r in rows:
        print(f"{r['battery_scale']:5.2f}  {r['from_nearest_mps']:.1e}  {r.get('from_secant_mps', float('nan')):.1e}"
              f"  {r.get('from_half_secant_mps', float('nan')):.1e}      {r['from_set_vehicle_start_mps']:.1e} "
              f"{r['set_vehicle_start']:12s} {r['first_solution_from_optimum_mps']:.1e}        {r['contraction']:.3f}")
    out = {"command": "python bench/sizing_loop_starts.py " + " ".join(argv or sys.argv[1:]),
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "ds_m": args.ds, "eps_mps": eps,
           "cases": rows,
           "starts_within_eps": {k: sum(r.get(f"from_{k}_mps", np.inf) <= eps for r in rows)
                                 for k in ("nearest", "secant", "half_secant", "set_vehicle_start")},
           "first_solutions_within_eps": sum(r["first_solution_from_optimum_mps"] <= eps for r in rows)}
    print(f"starts within eps: {out['starts_within_eps']} of {len(rows)}; first solutions within eps: "
          f"{out['first_solutions_within_eps']}")
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
