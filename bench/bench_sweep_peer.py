"""Sweep throughput against the peer (issue 14): cases per second on 2 workers.

    python bench/bench_sweep_peer.py [--workers 2] [--out bench/results/sweep_peer.json]

The same cases (EGU power x battery energy, all feasible) on the bundled Braunschweig cycle
at ds = 10 m: by ``socp.sweep`` (2 worker processes, structure reused between the cases of
a worker, warm starts from finished cases: apps/sweep/order.py) and by the peer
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

Whole processes (issue 28, item 4; ``--part processes``): a 5 x 4 sizing sweep (battery x
generator scale) of the built-in line's first 12 intervals (10.05 km) at ds = 10 m on 2
workers, as a user runs it: ``python -m socp sweep SWEEP.toml --out DIR --workers 2
--quiet`` timed from outside (process start, imports, the pool, the figures and files
included), beside the peer run as one process too (``--peer-run``: its imports and pool
start counted once, its 20 cases on a pool of 2 forked from it). With ``--base-site DIR``
(a copy of another commit's package: ``socp/`` with ``model/`` and ``assemble/`` copied in
as ``socp/model`` and ``socp/assemble``, put first on PYTHONPATH), the same commands of that
commit run alternately with ours, round by round, plus a 2-case sweep and ``socp run`` of
the line. Each command's CPU time over its whole process tree (the command, its forkserver
and workers, sampled with psutil) is reported beside its wall time: on a machine shared with
other jobs the wall times swell with their load, the CPU times hardly; that CPU is also
split by process (the command's main process, its forkserver, its workers summed, the
resource tracker), and a case's CPU (the 20- and 2-case sweeps' difference over 18 cases)
is told from the sweep's fixed part (the 2-case sweep less two cases: start-up, imports,
the pool, the files), and each side's SCP solves of its 20-case sweeps (which the load does
not change). In-process figure beside: ``socp.sweep`` of the same 20 cases called
in this process (its forkserver already started). ``--no-peer`` prints the rounds' figures
only (no peer, nothing written): a quick look at ours beside the base.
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


LINE_GRID = {"battery_scale": [0.6, 1.0, 1.5, 2.2, 3.0], "generator_scale": [0.8, 0.9, 1.0, 1.1]}
LINE_STOPS = 13  # the built-in line's first 12 intervals


def _peer_case(params: dict, route: str = "braunschweig") -> dict:
    warnings.simplefilter("ignore")
    import peer_cvxpy

    import socp
    from socp.apps.sweep.cases import prepare, route_spec
    from socp.core.scp import node_weights

    start = time.perf_counter()
    grid, v_ref = prepare(route_spec(route), 10.0)
    veh = socp.vehicle(**params)
    if v_ref is None:  # a route file: the automatic reference, as socp's first solve uses it
        from socp.core.reference import check_schedule, initial_reference

        v_ref = initial_reference(grid, veh, check_schedule(grid, veh))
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


def line_toml(n_stops: int = LINE_STOPS) -> str:
    """The built-in line cut after its ``n_stops``-th stop, as a route file: its stops, and its
    speed limits and grade up to there (the grade's first breakpoint at or past the end kept)."""
    import tomllib

    data = tomllib.loads((ROOT / "model" / "lines" / "example_line.toml").read_text())
    stops = data["stops"][:n_stops]
    end = stops[-1]["position_m"]
    limit, grade = data["speed_limit"], data["grade"]
    n_limit = sum(1 for x in limit["position_m"] if x < end)
    n_grade = next(i for i, x in enumerate(grade["position_m"]) if x >= end) + 1
    out = [f'name = "Example line, {n_stops - 1} intervals"']
    for stop in stops:
        out += ["[[stops]]"] + [f"{k} = {float(v)!r}" for k, v in stop.items()]
    out += ["[speed_limit]", f"position_m = {limit['position_m'][:n_limit]}", f"kmh = {limit['kmh'][:n_limit]}",
            "[grade]", f"position_m = {grade['position_m'][:n_grade]}", f"percent = {grade['percent'][:n_grade]}"]
    return "\n".join(out) + "\n"


def peer_run(route: str, workers: int, out: str) -> None:
    """``--peer-run``: the peer's sweep of LINE_GRID on ``route`` as one process (imports once,
    a pool of ``workers`` forked from it); writes each case's fuel to ``out`` as JSON."""
    import socp  # noqa: F401 - the peer's grid, reference and check come from it
    from socp.apps.sweep import expand_cases

    warnings.simplefilter("ignore")
    import peer_cvxpy  # noqa: F401 - imported here, once, before the pool forks

    cases = expand_cases(LINE_GRID)
    with ProcessPoolExecutor(workers) as pool:
        peer = list(pool.map(_peer_case, cases, [route] * len(cases)))
    Path(out).write_text(json.dumps([{**c, **p} for c, p in zip(cases, peer)]))


def _role(proc, root_pid: int, forkserver_pid: int | None) -> str:
    """What a process of a command's tree is: its main process, the forkserver, a pool worker
    (a child of the forkserver or of the main), or another helper (the resource tracker)."""
    if proc.pid == root_pid:
        return "main"
    parent = proc.ppid()
    if parent == forkserver_pid:  # forked: the forkserver's command line too
        return "workers"
    line = " ".join(proc.cmdline())
    if parent == root_pid and "forkserver" in line:
        return "forkserver"
    return "workers" if parent == root_pid and "resource_tracker" not in line else "other"


def _timed(cmd: list[str], env: dict | None = None, cwd: Path | None = None,
           ok=(0,)) -> tuple[float, float | None, dict | None]:
    """(wall s, CPU s of the whole process tree, that CPU by process role) of ``cmd``. The
    CPU time (user + system of the command, its forkserver and workers, each sampled every
    50 ms until it exits: a process's last 50 ms may be missed) is what a loaded machine
    does not inflate as it does the wall time. By role (:func:`_role`): main, forkserver,
    workers (summed), other. None without psutil. ``cwd``: run it there (outside the
    checkout, whose ``socp/`` would come first on ``python -m``'s path, before
    ``--base-site``'s). An exit status not in ``ok`` ends the benchmark (``socp`` exits 2
    where a case ends not optimal, e.g. a sweep's infeasible corner)."""
    import subprocess
    import tempfile

    try:
        import psutil
    except ImportError:
        psutil = None
    cpu: dict[int, float] = {}
    role: dict[int, str] = {}
    with tempfile.TemporaryFile("w+") as err:
        start = time.perf_counter()
        proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=err)
        while proc.poll() is None:
            if psutil is not None:
                try:
                    root = psutil.Process(proc.pid)
                    # the main's own children first: the forkserver is known before its workers
                    tree = [root, *sorted(root.children(recursive=True), key=lambda p: p.ppid() != proc.pid)]
                    server = next((p.pid for p in tree if p.pid in role and role[p.pid] == "forkserver"), None)
                    for p in tree:
                        if p.pid not in role:
                            role[p.pid] = _role(p, proc.pid, server)
                            if role[p.pid] == "forkserver":
                                server = p.pid
                        t = p.cpu_times()
                        cpu[p.pid] = max(cpu.get(p.pid, 0.0), t.user + t.system)
                except psutil.Error:  # a process ended between the listing and the look
                    pass
            time.sleep(0.05)
        wall = time.perf_counter() - start
        if proc.returncode not in ok:
            err.seek(0)
            raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}): {err.read()[-2000:]}")
    if psutil is None:
        return wall, None, None
    by_role = {r: 0.0 for r in ("main", "forkserver", "workers", "other")}
    for pid, t in cpu.items():
        by_role[role.get(pid, "other")] += t
    return wall, sum(cpu.values()), by_role


def processes(args) -> dict:
    """Whole processes on the 12-interval line (module docstring): ours, the base commit's
    (``--base-site``), round by round, and the peer's once."""
    import csv
    import os
    import statistics
    import subprocess
    import tempfile

    import socp
    from socp.apps.sweep import expand_cases

    tmp = Path(tempfile.mkdtemp(prefix="sweep-peer-"))
    (tmp / "line.toml").write_text(line_toml())
    grid_text = "\n".join(f"{k} = {v}" for k, v in LINE_GRID.items())
    (tmp / "sweep20.toml").write_text(f'routes = ["line.toml"]\nds = 10.0\n[grid]\n{grid_text}\n')
    (tmp / "sweep2.toml").write_text('routes = ["line.toml"]\nds = 10.0\n[grid]\nbattery_scale = [1.0, 1.5]\n')
    sides = {"ours": dict(os.environ)}
    if args.base_site:
        sides["base"] = {**os.environ, "PYTHONPATH": os.pathsep.join([args.base_site, os.environ.get("PYTHONPATH", "")])}
    py = [sys.executable, "-m", "socp"]
    commands = {
        "sweep20": lambda d: py + ["sweep", str(tmp / "sweep20.toml"), "--out", str(d), "--workers", str(args.workers),
                                   "--quiet"],
        "sweep2": lambda d: py + ["sweep", str(tmp / "sweep2.toml"), "--out", str(d), "--workers", str(args.workers),
                                  "--quiet"],
        "run": lambda d: py + ["run", str(tmp / "line.toml"), "--ds", "10", "--out", str(d), "--quiet"],
    }
    packages = {side: subprocess.run([sys.executable, "-c", "import socp; print(socp.__path__[0])"], env=env, cwd=tmp,
                                     capture_output=True, text=True, check=True).stdout.strip()
                for side, env in sides.items()}  # what each side runs, recorded
    if args.base_site:
        assert packages["base"].startswith(str(Path(args.base_site).resolve())), packages
    print(f"packages: {packages}", flush=True)
    for side, env in sides.items():  # numba's cache of each side on disk before any clock
        _timed(commands["sweep2"](tmp / f"warm-{side}"), env, tmp)
    times = {side: {name: [] for name in commands} for side in sides}
    cpus = {side: {name: [] for name in commands} for side in sides}
    roles = {side: {name: [] for name in commands} for side in sides}
    for r in range(args.rounds):
        for side in (list(sides) if r % 2 == 0 else list(sides)[::-1]):
            for name, cmd in commands.items():
                wall, cpu, by_role = _timed(cmd(tmp / f"{side}-{name}-{r}"), sides[side], tmp)
                times[side][name].append(wall)
                cpus[side][name].append(cpu)
                roles[side][name].append(by_role)
            print(f"round {r + 1} {side}: " + ", ".join(
                f"{n} {t[-1]:.2f} s ({cpus[side][n][-1]:.2f} CPU s: "
                + " ".join(f"{k} {v:.2f}" for k, v in (roles[side][n][-1] or {}).items()) + ")"
                for n, t in times[side].items()), flush=True)
    med = {side: {n: statistics.median(t) for n, t in ts.items()} for side, ts in times.items()}
    med_cpu = {side: {n: statistics.median(t) for n, t in ts.items()} for side, ts in cpus.items()}
    med_roles = {side: {n: {k: statistics.median(r[k] for r in rs) for k in rs[0]} for n, rs in by.items() if rs[0]}
                 for side, by in roles.items()}
    n_cases = len(expand_cases(LINE_GRID))
    # SCP solves of each side's 20-case sweeps (results.csv): what a loaded machine does not change
    solves = {side: [sum(int(r["iterations"]) for r in csv.DictReader(open(tmp / f"{side}-sweep20-{r}" / "results.csv")))
                     for r in range(args.rounds)] for side in sides}
    # a case's CPU beside the sweep's fixed part (start-up, imports, pool, files), from the 20- and 2-case sweeps
    marginal = {side: (c["sweep20"] - c["sweep2"]) / (n_cases - 2) for side, c in med_cpu.items()}
    fixed = {side: med_cpu[side]["sweep2"] - 2 * marginal[side] for side in med_cpu}
    print(json.dumps({"median_s": med, "median_tree_cpu_s": med_cpu, "median_cpu_by_process_s": med_roles,
                      "marginal_case_cpu_s": marginal, "fixed_cpu_s": fixed, "sweep20_scp_solves": solves}, indent=1),
          flush=True)
    if args.no_peer:
        return None
    peer_file = tmp / "peer.json"
    peer_s, peer_cpu_s, _ = _timed([sys.executable, str(Path(__file__).resolve()), "--peer-run", str(tmp / "line.toml"),
                                    "--workers", str(args.workers), "--out", str(peer_file)], cwd=tmp)
    peer = json.loads(peer_file.read_text())
    assert all(p["ok"] for p in peer)
    ours_rows = {(float(r["battery_scale"]), float(r["generator_scale"])): r
                 for r in csv.DictReader(open(tmp / f"ours-sweep20-{args.rounds - 1}" / "results.csv"))}
    assert all(r["status"] == "optimal" and r["verified"] == "True" for r in ours_rows.values())
    fuel_diff = max(abs(p["fuel_mj"] - float(ours_rows[(p["battery_scale"], p["generator_scale"])]["fuel_mj"]))
                    / p["fuel_mj"] for p in peer)
    # in-process beside: the same 20 cases by socp.sweep in this process (the forkserver started by a first call)
    cases = expand_cases(LINE_GRID)
    socp.sweep(cases[:2], [str(tmp / "line.toml")], ds=10.0, workers=args.workers)
    start = time.perf_counter()
    socp.sweep(cases, [str(tmp / "line.toml")], ds=10.0, workers=args.workers)
    in_process_s = time.perf_counter() - start
    out = {"command": "python bench/bench_sweep_peer.py " + " ".join(sys.argv[1:]), "route": "example line, 12 intervals",
           "packages": packages,
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "load_average_at_end": os.getloadavg(),
           "distance_m": float(socp.load_route(tmp / "line.toml").stop_positions_m[-1]),
           "grid": LINE_GRID, "cases": len(cases), "workers": args.workers, "rounds": args.rounds,
           "process_s": times, "median_s": med, "process_tree_cpu_s": cpus, "median_tree_cpu_s": med_cpu,
           "median_cpu_by_process_s": med_roles, "marginal_case_cpu_s": marginal, "fixed_cpu_s": fixed,
           "peer_process_s": peer_s, "peer_tree_cpu_s": peer_cpu_s,
           "ratio_peer_over_ours": peer_s / med["ours"]["sweep20"],
           "cpu_ratio_peer_over_ours": peer_cpu_s / med_cpu["ours"]["sweep20"],
           "marginal_case_s": (med["ours"]["sweep20"] - med["ours"]["sweep2"]) / (len(cases) - 2),
           "in_process_sweep20_s": in_process_s, "max_fuel_rel_diff": fuel_diff,
           "scp_solves": sum(int(r["iterations"]) for r in ours_rows.values()), "sweep20_scp_solves": solves}
    if "base" in med:
        out["ratio_peer_over_base"] = peer_s / med["base"]["sweep20"]
        out["base_over_ours"] = {n: med["base"][n] / med["ours"][n] for n in commands}
        out["cpu_base_over_ours"] = {n: med_cpu["base"][n] / med_cpu["ours"][n] for n in commands}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "sweep_peer.json"))
    ap.add_argument("--part", choices=("in-process", "processes", "both"), default="both")
    ap.add_argument("--rounds", type=int, default=2, help="whole-process rounds (ours and base alternately)")
    ap.add_argument("--base-site", help="a copy of another commit's package, run beside ours (module docstring)")
    ap.add_argument("--no-peer", action="store_true",
                    help="--part processes: ours (and --base-site's) only, printed; no peer, nothing written")
    ap.add_argument("--peer-run", metavar="ROUTE", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.peer_run:
        return peer_run(args.peer_run, args.workers, args.out)
    path = Path(args.out)
    result = json.loads(path.read_text()) if path.exists() else {}
    if args.part in ("processes", "both"):
        result["processes"] = processes(args)
        if result["processes"] is None:  # --no-peer: printed only
            return
        print(json.dumps(result["processes"], indent=1), flush=True)
        path.write_text(json.dumps(result, indent=1) + "\n")
    if args.part in ("in-process", "both"):
        result.update(in_process(args))
        path.write_text(json.dumps(result, indent=1) + "\n")


def in_process(args) -> dict:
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
    return out


if __name__ == "__main__":
    main()
