"""Project vs modelling-layer peer, and how time grows with the node count (issue 6).

Run (one run, same machine, cases interleaved; each case in a fresh process so that its
peak memory is its own):

    python bench/bench_scaling.py            # the committed results: bench/results/scaling.json + .png
    python bench/bench_scaling.py --quick    # ds = 10, 5 only
    python bench/bench_scaling.py --ds 2 1   # chosen spacings
    python bench/bench_scaling.py --ds 10 5 2 1 --compare ../base --out bench/results/scaling_vs_base.json
                                             # and each project case again with the checkout
                                             # ../base (e.g. `git worktree add ../base 454fa65`)

Per size: node count, Clarabel n and m (m of the full problem, and the rows Clarabel saw
in the last solve after screening), assembly time, mean per-iteration update time,
Clarabel solve time, interior-point and SCP iterations, total wall time, peak memory, fuel,
and the ratio peer/project. Both solve the same discrete problem (bench/peer_cvxpy.py,
"cones" formulation, checked against the project by tests/test_solve.py) to the same
eq. (25) rule (eps = 1e-3 m/s) and Clarabel's default final tolerance (1e-8). The peer is
left out above PEER_MAX_NODES nodes, where it takes minutes. Each case also records its CPU
time (``time.process_time`` around the solve: on a shared machine the wall time of a
single-threaded run is stretched by the load, its CPU time much less).

``--compare CHECKOUT`` runs every project case a second time with the package of another
checkout of this repository (first on ``PYTHONPATH``, through a temporary folder that lays
out ``socp`` with its ``model`` and ``assemble`` as the installed package does), the two
interleaved case by case, and reports their ratios (wall and CPU). ``--base SITE`` does the
same with a package installed into a folder (``pip install --no-deps --target SITE <checkout>``),
put first on ``PYTHONPATH`` as it is.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))  # the CVXPY peer; socp itself is the installed package
PEER_MAX_NODES = 20000
ROUTES = ("builtin", "braunschweig")
DS = (10.0, 5.0, 2.0, 1.0, 0.5, 0.22)  # 0.22 m: about 100 000 nodes on the built-in line


def _route(name):
    import socp
    from socp.model import cycles_to_route, resolve_cycle

    if name == "builtin":
        return socp.builtin_route()
    if name.endswith(".toml"):  # a route file (e.g. a held-out line of bench/lines_2m.py)
        return socp.load_route(name)
    return cycles_to_route([resolve_cycle(name)]).route


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def case_project(route_name: str, ds: float) -> dict:
    import socp

    route = _route(route_name)
    socp.solve(route, ds=10.0)  # warm: numba cache load, imports
    start, cpu = time.perf_counter(), time.process_time()
    res = socp.solve(route, ds=ds)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    s = res.summary(reference=False, sensitivities=False)
    levels = [res] + []
    r = res.coarse
    while r is not None:
        levels.append(r)
        r = r.coarse
    hist = [it for lv in levels for it in lv.history]
    return {
        "impl": "project", "route": route_name, "ds_m": ds, "nodes": res.grid.n_nodes,
        "n": None, "m": None, "m_solver_final": res.history[-1].rows, "ok": res.ok, "fuel_mj": s["fuel_mj"],
        "assembly_s": float(sum(lv.assembly_time_s for lv in levels)),
        "update_per_iteration_s": float(np.mean([it.update_time_s for it in hist if it.iteration > 1] or [0.0])),
        # every Clarabel solve(): SCP iterations of all levels and the exact re-drives
        "clarabel_s": float(s["clarabel_time_s"] + sum(it.solve_time_s for lv in levels[1:] for it in lv.history)),
        # Clarabel's set-up of every solver (ordering, symbolic factor): outside solve() too
        "clarabel_setup_s": float(s["clarabel_setup_time_s"] + sum(lv.clarabel_setup_time_s for lv in levels[1:])),
        "ipm_iterations": int(sum(it.ipm_iterations for it in hist)),
        "scp_iterations": res.iterations, "scp_iterations_all_levels": [lv.iterations for lv in levels],
        "total_s": wall, "cpu_s": cpu, "solve_time_s": s["solve_time_s"], "peak_mib": _peak_mib(),
        "package": str(Path(socp.__file__).resolve().parent),
        # the fine grid's convex solves (issue 14's limit: at least two) and what the rest costs
        "fine_solves": res.iterations,
        "fine_clarabel_s": float(sum(it.solve_time_s for it in res.history)),
        "total_over_fine_clarabel": wall / float(sum(it.solve_time_s for it in res.history)),
        "share_coarse_levels": float(sum(lv.solve_time_s for lv in levels[1:2])) / wall,
        "share_exact_redrive": float(s["evaluation_time_s"]) / wall,
        "share_assembly": float(res.assembly_time_s) / wall,
        "share_clarabel_setup": float(s["clarabel_setup_time_s"]) / wall,
    }


def case_peer(route_name: str, ds: float) -> dict:
    import cvxpy as cp

    import peer_cvxpy
    from socp.model import Vehicle, make_grid
    from socp.core.reference import initial_reference
    from socp.core.scp import node_weights

    warnings.simplefilter("ignore")
    route = _route(route_name)
    grid, veh = make_grid(route, ds), Vehicle()
    start, cpu = time.perf_counter(), time.process_time()
    v_ref = initial_reference(grid, veh)  # the same first reference as the project's
    w = node_weights(grid)  # the project's eq. (25) weights, the same stopping rule
    compile_s = solve_s = 0.0
    ipm = 0
    for it in range(1, 21):
        p = peer_cvxpy.PeerProblem(grid, veh, v_ref, "cones")
        obj, v = p.solve()
        compile_s += p.problem.compilation_time
        solve_s += p.problem.solver_stats.solve_time
        ipm += p.problem.solver_stats.num_iters
        delta = np.sum(np.abs(v - v_ref) * w) / grid.length_m
        v_ref = v
        if delta <= 1e-3:
            break
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    data = p.problem.get_problem_data(cp.CLARABEL)[0]
    from socp import evaluate_profile

    ev = evaluate_profile(grid, veh, v)
    return {
        "impl": "peer", "route": route_name, "ds_m": ds, "nodes": grid.n_nodes,
        "n": int(data["A"].shape[1]), "m": int(data["A"].shape[0]), "ok": bool(ev.drivable and ev.verification.ok),
        "fuel_mj": ev.verification.fuel_j / 1e6 if ev.drivable else None, "assembly_s": compile_s,
        "update_per_iteration_s": None, "clarabel_s": solve_s, "ipm_iterations": ipm, "scp_iterations": it,
        "total_s": wall, "cpu_s": cpu, "peak_mib": _peak_mib(),
    }


def _problem_size(route_name, ds):
    from socp.assemble import build_scp_problem
    from socp.model import Vehicle, make_grid
    from socp.core.reference import initial_reference

    grid, veh = make_grid(_route(route_name), ds), Vehicle()
    p = build_scp_problem(grid, veh, initial_reference(grid, veh))
    return p.n, p.m


def _package_dir(checkout: Path) -> Path:
    """A folder whose ``socp`` is ``checkout``'s package laid out as installed (its ``model``
    and ``assemble`` inside), to put first on PYTHONPATH."""
    import tempfile

    out = Path(tempfile.mkdtemp(prefix="socp-compare-")) / "socp"
    out.mkdir()
    for item in (checkout / "socp").iterdir():
        (out / item.name).symlink_to(item.resolve())
    for sub in ("model", "assemble"):
        (out / sub).symlink_to((checkout / sub).resolve())
    return out.parent


def best_case(impl, route, ds, pythonpath: Path | None = None, repeat: int = 1) -> dict:
    """The run of least wall time of ``repeat`` (each records its CPU time too)."""
    runs = [run_case(impl, route, ds, pythonpath) for _ in range(repeat)]
    ok = [r for r in runs if "total_s" in r]
    if not ok:
        return runs[0]
    best = min(ok, key=lambda r: r["total_s"])
    if repeat > 1:
        best["runs_total_s"], best["runs_cpu_s"] = [r["total_s"] for r in ok], [r["cpu_s"] for r in ok]
    return best


def run_case(impl, route, ds, pythonpath: Path | None = None) -> dict:
    env = None
    if pythonpath is not None:
        import os

        env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    out = subprocess.run([sys.executable, __file__, "--case", impl, route, str(ds)], capture_output=True, text=True,
                         cwd=ROOT, env=env)
    if out.returncode != 0:
        return {"impl": impl, "route": route, "ds_m": ds, "error": out.stderr.strip().splitlines()[-1:]}
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", nargs=3)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--ds", type=float, nargs="+", help=f"node spacings (default {DS})")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "scaling.json"))
    ap.add_argument("--compare", help="another checkout: each project case again with its package")
    ap.add_argument("--base", help="a folder with another installed socp (pip install --target): as --compare")
    ap.add_argument("--routes", nargs="+", choices=ROUTES, default=list(ROUTES))
    ap.add_argument("--repeat", type=int, default=1, help="project cases: the best of this many runs each")
    args = ap.parse_args(argv)
    base = _package_dir(Path(args.compare)) if args.compare else (Path(args.base) if args.base else None)
    if args.case:
        impl, route, ds = args.case
        rec = (case_project if impl == "project" else case_peer)(route, float(ds))
        if impl == "project":
            rec["n"], rec["m"] = _problem_size(route, float(ds))
        print(json.dumps(rec))
        return 0
    ds_list = DS[:2] if args.quick else tuple(args.ds or DS)
    records = []
    for i, route in enumerate(args.routes):
        for j, ds in enumerate(ds_list):
            if base is not None and (i + j) % 2:  # interleaved, the order alternating
                other = best_case("project", route, ds, base, args.repeat)
            proj = best_case("project", route, ds, repeat=args.repeat)
            if base is not None and not (i + j) % 2:
                other = best_case("project", route, ds, base, args.repeat)
            records.append(proj)
            if base is not None:
                other["impl"] = "compare"
                records.append(other)
                if "total_s" in other and "total_s" in proj:
                    other["ratio_over_project"] = other["total_s"] / proj["total_s"]
                    other["cpu_ratio_over_project"] = other["cpu_s"] / proj["cpu_s"]
                    other["fuel_rel_diff"] = abs(other["fuel_mj"] - proj["fuel_mj"]) / proj["fuel_mj"]
            nodes = proj.get("nodes", 0)
            if nodes and nodes <= PEER_MAX_NODES:
                peer = run_case("peer", route, ds)
                records.append(peer)
                if "total_s" in peer and "total_s" in proj:
                    peer["ratio_peer_over_project"] = peer["total_s"] / proj["total_s"]
                    peer["fuel_rel_diff"] = abs(peer["fuel_mj"] - proj["fuel_mj"]) / proj["fuel_mj"]
            print(_row(proj), flush=True)
            if base is not None:
                print(_row(other), flush=True)
            if nodes and nodes <= PEER_MAX_NODES:
                print(_row(peer), flush=True)
            else:
                print(f"{'peer':>8} {route:>13} {ds:>6g}  left out (> {PEER_MAX_NODES} nodes)", flush=True)
    fit = {}
    for route in args.routes:
        pts = [(r["nodes"], r["total_s"]) for r in records if r.get("impl") == "project" and r.get("route") == route
               and "total_s" in r and r["nodes"] >= 1500]
        if len(pts) >= 2:
            x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
            fit[route] = float(np.polyfit(x, y, 1)[0])
    out = {
        "machine": {"platform": platform.platform(), "python": platform.python_version(), "cores": __import__("os").cpu_count(),
                    "processor": platform.processor()},
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "command": "python bench/bench_scaling.py" + (" --quick" if args.quick else "")
        + (" --ds " + " ".join(f"{d:g}" for d in args.ds) if args.ds else "")
        + (f" --compare {args.compare}" if args.compare else "")
        + (f" --base {args.base}" if args.base else "")
        + (" --routes " + " ".join(args.routes) if args.routes != list(ROUTES) else "")
        + (f" --repeat {args.repeat}" if args.repeat > 1 else ""),
        "load_average": __import__("os").getloadavg(),
        "records": records, "fitted_exponent_total_time_vs_nodes": fit,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    _plot(records, fit, Path(args.out).with_suffix(".png"))
    print("fitted exponent (project total time vs nodes):", fit)
    return 0


def _row(r) -> str:
    if "error" in r:
        return f"{r['impl']:>8} {r['route']:>13} {r['ds_m']:>6g}  ERROR {r['error']}"
    ratio = f"{r['ratio_peer_over_project']:.1f}x" if "ratio_peer_over_project" in r else ""
    if "ratio_over_project" in r:
        ratio = f"{r['ratio_over_project']:.2f}x (cpu {r['cpu_ratio_over_project']:.2f}x)"
    seen = f"({r['m_solver_final']})" if r.get("m_solver_final") else ""
    return (f"{r['impl']:>8} {r['route']:>13} {r['ds_m']:>6g} {r['nodes']:>7} n={r['n']:>7} m={r['m']:>8}{seen:>10} "
            f"asm {r['assembly_s']:6.2f}s clarabel {r['clarabel_s']:7.2f}s ipm {r['ipm_iterations']:>4} "
            f"scp {r['scp_iterations']:>2} total {r['total_s']:7.2f}s cpu {r.get('cpu_s', float('nan')):7.2f}s peak {r['peak_mib']:6.0f}MiB "
            f"fuel {r['fuel_mj']:.4f} {ratio}{_outside(r)}"
            + (f" fine solves {r['fine_solves']}, total/fine Clarabel {r['total_over_fine_clarabel']:.2f}"
               if "fine_solves" in r else ""))


def _outside(r) -> str:
    """Share of the wall time outside Clarabel's solve(), and of it Clarabel's own set-up."""
    if "clarabel_setup_s" not in r:
        return ""
    out = 1 - r["clarabel_s"] / r["total_s"]
    return f" outside solve() {100 * out:.1f}% (Clarabel set-up {100 * r['clarabel_setup_s'] / r['total_s']:.1f}%)"


def _plot(records, fit, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    for route, marker in zip(ROUTES, "os"):
        for impl, color in (("project", "tab:blue"), ("peer", "tab:red")):
            pts = sorted((r["nodes"], r["total_s"]) for r in records
                         if r.get("impl") == impl and r.get("route") == route and "total_s" in r)
            if pts:
                label = f"{impl}, {route}" + (f" (slope {fit[route]:.2f})" if impl == "project" and route in fit else "")
                ax.loglog(*zip(*pts), marker=marker, color=color, label=label, ls="-" if route == "builtin" else "--")
    ax.set_xlabel("nodes")
    ax.set_ylabel("total wall time (s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    sys.exit(main())
