"""Clarabel settings that could make the fine solves cheaper without changing the answer (issue 28).

Run (not part of the test suite; a few minutes on 2 cores):

    python bench/clarabel_settings.py [--ds 2] [--repeat 3] [--out bench/results/clarabel_settings.txt]

The problem is the one the SCP solves at the built-in line's second fine iteration at ``--ds``:
the continuation's 4x level (``continuation.coarse_start``), one fine solve from its start,
the screened row set settled there, re-linearised at that solution. Each variant is a fresh
``conic.ConicSolver`` on that problem with the SCP's final settings (``conic.FAST_SETTINGS``:
no equilibration, no iterative refinement, 1e-8) and the variant's changes; the variants run
interleaved, the order reversed every round. Reported per variant: the least set-up and solve
times over the rounds, wall and CPU (``time.process_time``: on a shared machine the wall time
is stretched by the load), interior-point iterations, status, and the difference to the
base variant's objective and node speeds (the answer must not change: the speeds to 1e-6 m/s).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
VARIANTS = {
    "base (FAST_SETTINGS, qdldl)": {},
    "faer, 1 thread": {"direct_solve_method": "faer", "max_threads": 1},
    "faer, 2 threads": {"direct_solve_method": "faer", "max_threads": 2},
    "static regularisation 1e-7": {"static_regularization_constant": 1e-7},
    "dynamic regularisation off": {"dynamic_regularization_enable": False},
    "max step fraction 0.995": {"max_step_fraction": 0.995},
    "equilibration, 1 iteration": {"equilibrate_enable": True, "equilibrate_max_iter": 1},
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ds", type=float, default=2.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "clarabel_settings.txt"))
    args = ap.parse_args(argv)
    import socp
    from socp.core.conic import FAST_SETTINGS, ConicSolver
    from socp.core.continuation import coarse_start
    from socp.core.scp import LOOSE_SETTINGS, ScpSolver
    from socp.model import make_grid

    route, vehicle = socp.builtin_route(), socp.Vehicle()
    fine = make_grid(route, args.ds)
    start = coarse_start(vehicle, fine, 1e-3, 20, {})
    scp = ScpSolver(fine, vehicle, start=start)
    scp.solver.set_settings(LOOSE_SETTINGS)
    sol, v1 = scp.solve_convex()
    scp.solver.settle(sol.x)
    scp.set_reference(v1)
    problem = getattr(scp.solver, "reduced", scp.problem)
    lines = [f"python bench/clarabel_settings.py --ds {args.ds:g} --repeat {args.repeat}  "
             f"({time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC, load average {np.round(__import__('os').getloadavg(), 1).tolist()})",
             f"problem: built-in line, {fine.n_nodes} nodes, second fine SCP iteration, screened: n = {problem.n}, m = {problem.m}"]
    print(lines[-1], flush=True)
    runs: dict[str, list] = {name: [] for name in VARIANTS}
    base = None
    names = list(VARIANTS)
    for rnd in range(args.repeat):
        for name in names if rnd % 2 == 0 else names[::-1]:
            w0, c0 = time.perf_counter(), time.process_time()
            solver = ConicSolver(problem, **{**FAST_SETTINGS, **VARIANTS[name]})
            w1, c1 = time.perf_counter(), time.process_time()
            out = solver.solve()
            w2, c2 = time.perf_counter(), time.process_time()
            del solver
            v = scp.layout.speeds_mps(out.x)
            if base is None:
                base = (out.objective, v)
            runs[name].append((w1 - w0, c1 - c0, w2 - w1, c2 - c1, out.ipm_iterations, out.status_name,
                               (out.objective - base[0]) / abs(base[0]), float(np.max(np.abs(v - base[1])))))
            print(f"round {rnd + 1} {name:<30} solve {w2 - w1:6.2f} s (CPU {c2 - c1:5.2f} s) {out.ipm_iterations} its",
                  flush=True)
    lines.append("| variant | set-up wall / CPU (s) | solve wall / CPU (s) | its | status | objective vs base | max dv (m/s) |")
    lines.append("|---|---|---|---|---|---|---|")
    for name, rs in runs.items():
        r = rs[0]
        lines.append(f"| {name} | {min(x[0] for x in rs):.2f} / {min(x[1] for x in rs):.2f} | "
                     f"{min(x[2] for x in rs):.2f} / {min(x[3] for x in rs):.2f} | {r[4]} | {r[5]} | {r[6]:+.1e} | {r[7]:.1e} |")
    text = "\n".join(lines) + "\n"
    print(text)
    Path(args.out).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
