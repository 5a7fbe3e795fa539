"""How close a coarse level's optimum lands to the fine one: the first fine SCP delta (issue 28, item 2).

Run (not part of the test suite; about a minute on 2 idle cores):

    python bench/prolongation_study.py [--ds 2] [--out bench/results/prolongation_study.txt]

The built-in line: the coarse levels the continuation would solve (``continuation._coarse_grid``,
SCP only) at 2, 4, 8 and 16 times the fine spacing, and the fine optimum (``socp.solve``).
For each start handed to the fine grid, eq. (25)'s delta to the fine optimum
(``sum |v - v*| w / s_f``, m/s): the interpolated coarse optimum (``interpolate_speed``,
what the continuation does from 4x), and Richardson-type extrapolations from two levels
``v_a + r (v_a - v_b)``, ``r = (h_a^p - h^p) / (h_b^p - h_a^p)`` for orders ``p`` = 1, 2, in
``v`` and in ``v^2`` (capped by the speed limits, 0 at stops). The fine level needs two solves
when the first delta is within about 0.02 m/s (it contracts by about 0.045 a solve to eps = 1e-3).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ds", type=float, default=2.0)
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "prolongation_study.txt"))
    args = ap.parse_args(argv)
    import socp
    from socp.core.continuation import _coarse_grid, interpolate_speed
    from socp.core.scp import ScpSolver, node_weights
    from socp.model import make_grid

    route, vehicle, h = socp.builtin_route(), socp.Vehicle(), args.ds
    fine = make_grid(route, h)
    lines = [f"python bench/prolongation_study.py --ds {h:g}  ({time.strftime('%Y-%m-%d', time.gmtime())})"]

    def say(text):
        print(text, flush=True)
        lines.append(text)

    levels = {}
    for factor in (16, 8, 4, 2):
        grid = _coarse_grid(route, vehicle, factor * h)
        begin = time.perf_counter()
        levels[factor] = ScpSolver(grid, vehicle).run(1e-3, 30, evaluate=False)
        say(f"level {factor * h:g} m: {grid.n_nodes} nodes, {levels[factor].iterations} SCP solves, "
            f"{time.perf_counter() - begin:.1f} s")
    begin = time.perf_counter()
    result = socp.solve(route, vehicle, h)
    say(f"fine {h:g} m: {fine.n_nodes} nodes, {result.iterations} SCP solves from the 4x level, "
        f"{time.perf_counter() - begin:.1f} s, deltas {[round(i.delta_mps, 4) for i in result.history]}")
    v_fine, w = result.speed_mps, node_weights(fine)

    def delta(v):
        v = np.minimum(np.maximum(v, 0.0), fine.v_max_mps)
        v[fine.is_stop] = 0.0
        return float(np.sum(np.abs(v - v_fine) * w) / fine.length_m)

    v = {f: interpolate_speed(r, fine) for f, r in levels.items()}
    for f in levels:
        say(f"interpolated from {f * h:g} m: delta {delta(v[f]):.4f} m/s")
    for a, b in ((4, 16), (4, 8), (2, 4), (2, 8)):
        for p in (1, 2):
            r = ((a * h) ** p - h**p) / ((b * h) ** p - (a * h) ** p)
            in_v = delta(v[a] + r * (v[a] - v[b]))
            in_z = delta(np.sqrt(np.maximum(v[a] ** 2 + r * (v[a] ** 2 - v[b] ** 2), 0.0)))
            say(f"Richardson from {a * h:g} and {b * h:g} m, order {p}: delta {in_v:.4f} m/s (in v), {in_z:.4f} (in v^2)")
    Path(args.out).write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
