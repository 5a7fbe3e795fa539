"""The exact re-drive polished from the SCP's split (issue 28 item 1) against today's Clarabel solve.

Run (not part of the test suite; a few minutes on a shared machine, ``--quick`` leaves out the
built-in line at 2 m):

    python bench/bench_polish.py [--quick] [--out bench/results/polish.json]

For every case the SCP runs once as ``socp`` runs it; its re-drive's input (the converged
speeds and the SCP's own power split) is kept, and the re-drive is then timed twice side by
side in this process: Clarabel's fixed-speed solve (``evaluate_profile``, today's default)
and the polish first (``polish_split=True``: ``socp/core/polish.py``, Clarabel only if the
polish is not accepted). Reported per case: both times, the Clarabel re-drive's share of the
whole solve, whether the polish was accepted (and why not), and the relative difference of the
headline figure (fuel, or battery energy) between the two.

Cases: the built-in line at ds 10 m and 2 m, Braunschweig and the Nuremberg bus cycle
filtered at 10 m (real cycles), the DP line and the short line of the tests with each
powertrain, and the seeded random routes of ``tests/core/test_reliability.py``
(``tests/picks.py``) that reach a converged re-drive.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


class Spy:
    """Keeps the last re-drive's input of the SCP loop."""

    def __init__(self):
        import socp.core.scp as scp

        self.scp, self.inner, self.last = scp, scp.evaluate_profile, None
        scp.evaluate_profile = self

    def __call__(self, grid, vehicle, v, fallback=None, **kw):
        self.last = (grid, vehicle, np.array(v), fallback)
        return self.inner(grid, vehicle, v, fallback=fallback, **kw)

    def close(self):
        self.scp.evaluate_profile = self.inner


def cases(quick: bool):
    import socp
    from socp.model import load_route

    yield "built-in line 10 m", lambda: socp.solve(socp.builtin_route(), socp.Vehicle(), ds=10.0)
    if not quick:
        yield "built-in line 2 m", lambda: socp.solve(socp.builtin_route(), socp.Vehicle(), ds=2.0)
    from socp.apps.filtering import filter_cycles
    from socp.model import resolve_cycle

    for cycle in ("braunschweig", str(Path("/work/shared/cycles/bus_nuremberg_r36.csv"))):
        if cycle.endswith(".csv") and not Path(cycle).exists():
            continue
        yield f"cycle {Path(cycle).stem} 10 m", (lambda c=cycle: filter_cycles([resolve_cycle(c)], socp.Vehicle(), ds=10.0).result)
    from socp.model import powertrains

    for line in ("dp_line", "short_line"):
        route = load_route(REPO / "tests" / "data" / f"{line}.toml")
        for name in powertrains.names():
            yield f"{line} {name} 10 m", (lambda r=route, n=name: socp.solve(r, socp.vehicle(powertrain=n), ds=10.0))
    yield from random_cases()


def random_cases():
    """The default run's seeded random routes and vehicles, budgets as the test sets them."""
    sys.path[:0] = [str(REPO / "tests"), str(REPO / "tests" / "core")]
    import socp
    from picks import seeded_cases
    from socp.core.reference import minimum_time_profile
    from socp.model import make_grid
    from test_reliability import SEED, routes, vehicles

    for i, (route, vehicle) in enumerate(seeded_cases(lambda pick: (routes(pick), vehicles(pick)), 6, SEED)):
        ds = max(10.0, route.length_m / 1500)
        _, t_min = minimum_time_profile(make_grid(route, ds), vehicle)
        route = route.with_budgets(np.where(np.isfinite(t_min), route.budget_s / 1e3 * t_min, route.budget_s))
        yield f"random {i} ({route.length_m / 1e3:.1f} km, {ds:.0f} m)", (lambda r=route, v=vehicle, d=ds: socp.solve(r, v, ds=d))


def headline(ev, grid, vehicle) -> float:
    from socp.core.evaluate import figures

    f = figures(grid, vehicle, ev)
    return f.get("fuel_mj", f["energy_kwh_per_km"])


def measure(name, run):
    from socp.core.evaluate import evaluate_profile
    from socp.errors import SocpError

    spy = Spy()
    try:
        t0 = time.perf_counter()
        result = run()
        total = time.perf_counter() - t0
    except SocpError as err:
        return {"case": name, "skipped": f"{type(err).__name__}: {err}"[:200]}
    finally:
        spy.close()
    if spy.last is None or spy.last[3] is None or result.status != "optimal":
        return {"case": name, "skipped": f"no converged re-drive (status {result.status})"}
    grid, vehicle, v, split = spy.last
    t0 = time.perf_counter()
    clarabel = evaluate_profile(grid, vehicle, v, fallback=split, polish_split=False)
    t_clarabel = time.perf_counter() - t0
    t0 = time.perf_counter()
    polished = evaluate_profile(grid, vehicle, v, fallback=split, polish_split=True)
    t_polish = time.perf_counter() - t0
    a, b = headline(clarabel, grid, vehicle), headline(polished, grid, vehicle)
    return {"case": name, "nodes": int(grid.n_nodes), "solve_s": round(total, 4),
            "redrive_clarabel_s": round(t_clarabel, 4), "redrive_polish_s": round(t_polish, 4),
            "redrive_share": round(t_clarabel / total, 4), "polish": polished.polish[:240],
            "accepted": polished.polish == "accepted", "headline_rel_diff": float(abs(b - a) / abs(a)) if a else 0.0}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="leave out the built-in line at 2 m")
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "polish.json"))
    args = ap.parse_args()
    rows = []
    for name, run in cases(args.quick):
        rows.append(measure(name, run))
        r = rows[-1]
        if "skipped" in r:
            print(f"{name:42s} skipped: {r['skipped'][:80]}", flush=True)
        else:
            print(f"{name:42s} {r['nodes']:6d} nodes  Clarabel {r['redrive_clarabel_s']:.3f} s ({r['redrive_share']:.0%} of "
                  f"{r['solve_s']:.2f} s)  polish first {r['redrive_polish_s']:.3f} s  "
                  f"{'accepted' if r['accepted'] else r['polish'][:60]}  diff {r['headline_rel_diff']:.1e}", flush=True)
    done = [r for r in rows if "skipped" not in r]
    summary = {"re-drives": len(done), "accepted": sum(r["accepted"] for r in done),
               "fell_back": sum(not r["accepted"] for r in done),
               "largest_headline_rel_diff": max((r["headline_rel_diff"] for r in done), default=0.0)}
    print(summary)
    out = {"command": "python bench/bench_polish.py" + (" --quick" if args.quick else ""),
           "machine": platform.platform(), "python": platform.python_version(), "summary": summary, "cases": rows}
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
