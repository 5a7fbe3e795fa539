"""Time of the window choice against the number of traffic signals (issue 26).

Run (one run, same machine, sizes side by side):

    python bench/bench_signals.py            # the choice in-process, and `socp run` whole process
    python bench/bench_signals.py --no-run   # the choice only

Lines with a signal every 150 m and a stop after every 6 (``signal_lines.py``; each signal
green when a bus at the budgets' pace passes it, as on a recorded trip). The choice is the
reachability (``apps/signals/reach.py``: a fastest profile per signal) and the shortest
path (``paths.py``), timed in-process (median of 5). Whole process: ``socp run FILE --json``
in a fresh process, its wall time beside the report's own figures (the first choice, every
choice between the solves, the whole search with its full solves, the trial count).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import socp  # noqa: E402
from socp.apps.signals.paths import Choice, choose  # noqa: E402
from socp.apps.signals.reach import reach  # noqa: E402
from signal_lines import signal_line_mapping, signal_line_toml  # noqa: E402
from socp.model import route_from_mapping  # noqa: E402

SIZES = (10, 20, 40)
REPEATS = 5


def choice_time_s(n: int, ds: float) -> tuple[float, float, float]:
    """Median in-process time of the reachability, of the shortest path, and of both."""
    route = route_from_mapping(signal_line_mapping(n, green_at_pace=True))
    vehicle, target = socp.Vehicle(), np.zeros(n)
    reach(route, vehicle, ds)  # numba's compilation, outside the timing
    runs = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        where = reach(route, vehicle, ds)
        t1 = time.perf_counter()
        found = choose(where, target)
        t2 = time.perf_counter()
        assert isinstance(found, Choice), f"{n} signals: no plan"
        runs.append((t1 - t0, t2 - t1, t2 - t0))
    return tuple(float(np.median([r[k] for r in runs])) for k in range(3))


def whole_process(n: int, ds: float, folder: Path) -> dict:
    path = folder / f"line_{n}.toml"
    path.write_text(signal_line_toml(signal_line_mapping(n, green_at_pace=True)))
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "socp", "run", str(path), "--ds", str(ds), "--json", "--no-plot",
                           "--out", str(folder / f"out_{n}")], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode not in (0, 2):
        raise SystemExit(f"socp run failed on {n} signals: {done.stderr.strip()}")
    s = json.loads(done.stdout)
    sig = s["signals"]
    return {"process_s": wall, "status": s["status"], "search_s": sig["time_s"], "choices_s": sig["choice_time_s"],
            "trials": len(sig["trials"]), "on_green": sum(r["outside_green_s"] == 0.0 for r in sig["signals"])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ds", type=float, default=10.0)
    ap.add_argument("--no-run", action="store_true", help="time the choice in-process only")
    args = ap.parse_args()
    inproc = {n: choice_time_s(n, args.ds) for n in SIZES}
    print("window choice in-process (reach + path, median of 5): "
          + "; ".join(f"{n} signals {t[2] * 1e3:.0f} ms ({t[0] * 1e3:.0f} + {t[1] * 1e3:.0f})" for n, t in inproc.items()))
    if args.no_run:
        return
    with tempfile.TemporaryDirectory() as tmp:
        whole = {n: whole_process(n, args.ds, Path(tmp)) for n in SIZES}
    print("socp run, whole process: " + "; ".join(
        f"{n} signals {w['process_s']:.1f} s ({w['status']}, {w['on_green']}/{n} on green, {w['trials']} trials, "
        f"search {w['search_s']:.1f} s of which choices {w['choices_s'] * 1e3:.0f} ms)" for n, w in whole.items()))


if __name__ == "__main__":
    main()
