"""How close a coarse level's optimum lands to the fine one: the first fine SCP delta (issue 28, item 2).

Run (not part of the test suite; about a minute on 2 idle cores):

    python bench/prolongation_study.py [--ds 2] [--out bench/results/prolongation_study.txt]
    python bench/prolongation_study.py --graded [--route builtin|CYCLE] [--ds 2]
                                       # bench/results/prolongation_graded.txt

``--graded``: the graded level the continuation hands the fine grid
(``continuation.graded_coarse_grid``, solved as the continuation solves it), for several widths
of the zone kept at the fine spacing around each stop (in coarse spacings; 0: the uniform 4x
level), and the fine solves of ``socp.solve`` from it.

The built-in line: the coarse levels the continuation would solve (``continuation._coarse_grid``,
SCP only) at 2, 4, 8 and 16 times the fine spacing, and the fine optimum (``socp.solve``).
For each start handed to the fine grid, eq. (25)'s delta to the fine optimum
(``sum |v - v*| w / s_f``, m/s): the interpolated coarse optimum (``interpolate_speed``,
what the continuation does from 4x), and Richardson-type extrapolations from two levels
``v_a + r (v_a - v_b)``, ``r = (h_a^p - h^p) / (h_b^p - h_a^p)`` for orders ``p`` = 1, 2, in
``v`` and in ``v^2`` (capped by the speed limits, 0 at stops), and the best any coefficient
``r`` does (a sweep). The fine level needs two solves when the first delta is within about
0.02 m/s (it contracts by about 0.045 a solve to eps = 1e-3).

Then the second fine reference, after the first fine solve ``v1 = T(v0)`` from the 4x level's
``v0`` (its error to the fine optimum, which a plain second solve starts from): a scalar
extrapolation ``v1 + beta (v1 - v0)`` (the best beta of a sweep, and the cosine between the
step and the remaining error), and a coarse-grid correction of the map, ``v1 + P (T_c(r_c +
R (v1 - v0)) - T_c(r_c))``: the 4x level's own map (one coarse solve) standing in for the fine
map's Jacobian applied to the step (``R``, ``P``: interpolation between the grids). For two
fine solves that error must be within about eps.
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
    ap.add_argument("--out", default=None)
    ap.add_argument("--graded", action="store_true", help="the graded level, several near-stop widths")
    ap.add_argument("--route", default="builtin", help="builtin or a cycle name (with --graded)")
    args = ap.parse_args(argv)
    if args.graded:
        return _graded(args)
    args.out = args.out or str(REPO / "bench" / "results" / "prolongation_study.txt")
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
    say(f"fine {h:g} m: {fine.n_nodes} nodes, {result.iterations} SCP solves after the continuation's coarse level, "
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
    for a, b in ((2, 4), (4, 8)):  # factors of h: 4 and 8 m, 8 and 16 m at 2 m
        sweep = {r: delta(v[a] + r * (v[a] - v[b])) for r in (0.0, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0)}
        best = min(sweep, key=sweep.get)
        say(f"Richardson from {a * h:g} and {b * h:g} m, coefficient r swept over {sorted(sweep)}: "
            f"best r = {best:g}, delta {sweep[best]:.4f} m/s (r = 0, the interpolation: {sweep[0.0]:.4f})")
    _second_reference(route, vehicle, fine, v_fine, w, say)
    Path(args.out).write_text("\n".join(lines) + "\n")
    return 0


def _graded(args) -> int:
    import socp
    import socp.core.continuation as cont
    from socp.core.scp import ScpSolver, node_weights
    from socp.model import cycles_to_route, make_grid, resolve_cycle

    route = socp.builtin_route() if args.route == "builtin" else cycles_to_route([resolve_cycle(args.route)]).route
    vehicle, h = socp.Vehicle(), args.ds
    fine = make_grid(route, h)
    out = args.out or str(REPO / "bench" / "results" / "prolongation_graded.txt")
    lines = [f"python bench/prolongation_study.py --graded --route {args.route} --ds {h:g}  "
             f"({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())})"]

    def say(text):
        print(text, flush=True)
        lines.append(text)

    begin, cpu = time.perf_counter(), time.process_time()
    result = socp.solve(route, vehicle, h)
    say(f"socp.solve at {h:g} m: {fine.n_nodes} nodes, {time.perf_counter() - begin:.1f} s "
        f"({time.process_time() - cpu:.1f} s CPU), fine deltas {[round(i.delta_mps, 5) for i in result.history]}, "
        f"coarse level {result.coarse.grid.n_nodes if result.coarse is not None else None} nodes, "
        f"{result.coarse.iterations if result.coarse is not None else 0} solves, fuel {result.summary()['fuel_mj']:.7f} MJ")
    v_fine, w = result.speed_mps, node_weights(fine)
    width = cont.NEAR_STOP_COARSE_SEGMENTS
    try:
        for near in (0.0, 1.0, 2.0, 4.0, 8.0):
            cont.NEAR_STOP_COARSE_SEGMENTS = near
            grid = cont.graded_coarse_grid(fine, vehicle)
            begin = time.process_time()
            level = ScpSolver(grid, vehicle, screen=False).run(cont.COARSE_EPS_FACTOR * 1e-3, 30, evaluate=False)
            cpu = time.process_time() - begin
            v = cont.interpolate_speed(level, fine)
            say(f"fine nodes within {near:g} coarse spacings ({near * cont.CONTINUATION_FACTOR * h:g} m) of a stop: "
                f"{grid.n_nodes} nodes, {level.iterations} solves, {cpu:.2f} s CPU, delta to the fine optimum "
                f"{float(np.sum(np.abs(v - v_fine) * w) / fine.length_m):.4f} m/s")
    finally:
        cont.NEAR_STOP_COARSE_SEGMENTS = width
    Path(out).write_text("\n".join(lines) + "\n")
    return 0


def _second_reference(route, vehicle, fine, v_fine, w, say) -> None:
    """The second fine reference from the first fine solve (see the module docstring)."""
    from socp.core.continuation import COARSE_EPS_FACTOR, CONTINUATION_FACTOR, _coarse_grid, forces_on, interpolate_speed
    from socp.core.scp import LOOSE_SETTINGS, ScpSolver
    from socp.core.start import Start

    def err(x):
        x = np.maximum(x, 0.0)
        x[fine.is_stop] = 0.0
        return float(np.sum(np.abs(x - v_fine) * w) / fine.length_m)

    coarse_grid = _coarse_grid(route, vehicle, CONTINUATION_FACTOR * float(np.mean(fine.ds_m)))
    coarse = ScpSolver(coarse_grid, vehicle)
    level = coarse.run(COARSE_EPS_FACTOR * 1e-3, 20, evaluate=False)  # as the continuation
    r_c, g_c = coarse.v_ref.copy(), level.speed_mps.copy()
    v0 = interpolate_speed(level, fine)
    solver = ScpSolver(fine, vehicle, start=Start(v_ref_mps=v0, forces_n=forces_on(level, fine), source=level))
    solver.solver.set_settings(LOOSE_SETTINGS)
    _, v1 = solver.solve_convex()
    step = v1 - v0

    def size(x):
        return float(np.sum(np.abs(x) * w) / fine.length_m)

    say(f"first fine solve from the 4x level: delta |v1 - v0| {size(step):.4f} m/s; "
        f"error of v0 {err(v0):.4f} m/s, of v1 {err(v1):.4f} m/s (a plain second solve starts from v1)")
    sweep = {beta: err(v1 + beta * step) for beta in (-0.1, -0.05, -0.02, 0.0, 0.02, 0.05, 0.1)}
    best = min(sweep, key=sweep.get)
    left = v_fine - v1
    cos = float((left * w) @ step / np.sqrt(((left * w) @ left) * ((step * w) @ step)))
    say(f"scalar extrapolation v1 + beta (v1 - v0), beta swept over {sorted(sweep)}: best beta = {best:g}, "
        f"error {sweep[best]:.4f} m/s; cosine(remaining error, step) = {cos:.2f}")
    coarse.solver.set_settings(LOOSE_SETTINGS)
    coarse.set_reference(np.maximum(r_c + np.interp(coarse_grid.s_m, fine.s_m, step), 0.0))
    _, g_moved = coarse.solve_convex()
    correction = np.interp(fine.s_m, coarse_grid.s_m, g_moved - g_c)
    say(f"coarse-grid correction of the map: its size {size(correction):.4f} m/s "
        f"against the {err(v1):.4f} left; error of v1 + correction {err(v1 + correction):.4f} m/s")


if __name__ == "__main__":
    sys.exit(main())
