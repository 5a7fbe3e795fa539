"""Other sizing loops through the Python API: SCP solves and interior-point iterations.

Run (not part of the test suite; about two minutes with ``--versus``):

    python bench/sizing_loop_iterations.py [--versus SITE]

The line and grid of ``bench_sizing_loop.py`` (12-interval line, ds 10 m), each loop from a
solver solved for the default bus: generator scales 0.7-1.5 (9 cases), a 3x4 battery x
generator snake (battery 1-4 one way, back the other, generator 0.8, 1.0, 1.2), battery
scales 5 down to 0.6 (12 cases). Counted, not timed (the counts do not depend on the
machine's load): SCP solves and interior-point iterations per loop, and the start each case
took (``ScpSolver.start_kind``: o own, n nearest, e extrapolated; - before it existed).
``--versus SITE``: the same loops with the socp installed in SITE (``pip install --no-deps
--target SITE CHECKOUT``), in a process of its own. Out: bench/results/sizing_loop_iterations.json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sizing_loop import REPO, twelve_interval_line  # noqa: E402

LOOPS = {
    "generator 0.7-1.5": [dict(generator_scale=float(y)) for y in np.linspace(0.7, 1.5, 9)],
    "snake battery 1-4 x generator 0.8-1.2": [
        dict(battery_scale=x, generator_scale=y) for i, y in enumerate((0.8, 1.0, 1.2))
        for x in ((1.0, 2.0, 3.0, 4.0) if i % 2 == 0 else (4.0, 3.0, 2.0, 1.0))],
    "battery 5 to 0.6": [dict(battery_scale=float(x)) for x in np.linspace(5.0, 0.6, 12)],
}


def count() -> dict:
    import socp
    from socp import ScpSolver, make_grid

    base, grid = socp.Vehicle(), make_grid(twelve_interval_line(), 10.0)
    out = {"socp": socp.__file__}
    for name, cases in LOOPS.items():
        solver = ScpSolver(grid, base)
        solver.run()
        solves, ipm, starts, fuel = [], [], "", []
        for case in cases:
            solver.set_vehicle(base.resized(**case))
            starts += getattr(solver, "start_kind", "")[:1] or "-"
            r = solver.run()
            solves.append(r.iterations)
            ipm.append(sum(h.ipm_iterations for h in r.history))
            fuel.append(r.summary(reference=False)["fuel_mj"] if r.ok else float("nan"))
        out[name] = {"solves": solves, "ipm_iterations": ipm, "starts": starts, "fuel_mj": fuel}
        print(f"{name}: {sum(solves)} solves {solves}, {sum(ipm)} interior-point iterations, starts {starts}", flush=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--versus", metavar="SITE")
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "sizing_loop_iterations.json"))
    ap.add_argument("--just-count", action="store_true", help=argparse.SUPPRESS)  # the --versus child
    args = ap.parse_args(argv)
    found = {"command": "python bench/sizing_loop_iterations.py " + " ".join(argv or sys.argv[1:]), "this": count()}
    if args.versus:
        with tempfile.TemporaryDirectory() as tmp:
            env = {**os.environ, "PYTHONPATH": str(Path(args.versus).resolve())}
            out = Path(tmp) / "counts.json"
            subprocess.run([sys.executable, str(Path(__file__).resolve()), "--just-count", "--out", str(out)],
                           env=env, check=True, cwd=tmp)
            found["site"] = json.loads(out.read_text())["this"]
        for name in LOOPS:
            this, site = found["this"][name], found["site"][name]
            fuel = np.nanmax(np.abs(np.array(this["fuel_mj"]) - site["fuel_mj"]) / np.array(site["fuel_mj"]))
            print(f"{name}: this over site {sum(this['ipm_iterations']) / sum(site['ipm_iterations']):.2f} interior-point "
                  f"iterations, {sum(this['solves'])} solves against {sum(site['solves'])}, fuel within {fuel:.1e}")
    Path(args.out).write_text(json.dumps(found, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
