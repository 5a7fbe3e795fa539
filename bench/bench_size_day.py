"""Battery and charger sized together against a 4 x 4 sweep (issue 27), as whole processes.

Run (not part of the test suite; about 10-20 minutes on 2 shared cores):

    python bench/bench_size_day.py

Options: --file (default examples/size_day.toml), --workers (both's, default 2),
--repeats (default 1), --out (default bench/results/size_day.json), --base-site DIR: also
``socp size`` of another commit installed there (``pip install --no-deps --target DIR
CHECKOUT``), between the two (``base_size`` in the JSON).

The sizing file's day, bounds and prices, solved two ways, each as its own ``socp`` process
started from this script (start-up, imports and worker pools included):

1. ``socp sweep``: a 4 x 4 grid of ``battery_scale`` x ``charger_kw`` spanning the [size]
   bounds on the same day (every charger of the day at the case's power), ``--workers`` 2;
   each row's total cost per 100 km is its energy cost at the file's prices (the sweep's
   ``[cost]``) plus the battery and charger at the sizing's own cost model; the best grid
   case is the cheapest optimal one;
2. ``socp size --workers 2``: the battery scale by cutting planes on the sensitivities
   (the first two sizes, the base and one 5 % of the bounds beside it, solved at once on the
   two workers; ``search._kink_probe``), the charger inside each day's solve, each day from
   its trips driven alone.

Each repeat runs size then sweep, and the next in the other order, so that a drift of the
machine's load cancels in the means (``bench_size.compare_processes``; each run records the
machine's busy cores). The targets: the sizing's total cost at or below the
best grid case, in at most half of the sweep's wall time.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

from bench_size import compare_processes, write_result  # noqa: E402

POINTS = {"battery_scale": 4, "charger_kw": 4}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--file", default=str(REPO / "examples" / "size_day.toml"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--out", default=str(REPO / "bench" / "results" / "size_day.json"))
    ap.add_argument("--base-site", metavar="DIR", help="also socp size of the install in DIR (another commit)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        got = compare_processes(Path(args.file), args.workers, args.repeats, POINTS, Path(tmp),
                                base_site=args.base_site)
    ratio = got["time_ratio"]
    size_cost, grid_cost = got["size_cost_eur_per_100km"], got["grid_best_cost_eur_per_100km"]
    print(f"socp size {got['size_wall_s']:.1f} s, socp sweep (4 x 4, {args.workers} workers) {got['sweep_wall_s']:.1f} s: "
          f"{ratio:.2f} of the sweep's time (target <= 0.5); cost {size_cost:.4f} against the best grid case "
          f"{grid_cost:.4f} EUR/100 km (target: at or below)")
    if args.base_site:
        print(f"socp size of {args.base_site}: {got['base_size_wall_s']:.1f} s, {got['base_time_ratio']:.2f} of the "
              f"sweep's time, cost {got['base_size_cost_eur_per_100km']:.4f} EUR/100 km")
    write_result(args.out, "size_day", " ".join(["python", "bench/bench_size_day.py", *sys.argv[1:]]), **got,
                 targets_met={"time": ratio <= 0.5, "cost": size_cost <= grid_cost})
    return 0


if __name__ == "__main__":
    sys.exit(main())
