"""``socp sweep SWEEP.toml --out DIR``: a component-sizing sweep from a TOML file.

The file::

    routes = ["braunschweig", "lines/example.toml"]   # bundled cycles/lines, cycle CSVs, route TOMLs
    ds = 10.0                                          # node spacing, m (default 10)
    vehicle = "bus.toml"                               # optional base vehicle (or a [vehicle] table)
    scheduler = "local-cluster"                        # optional: Dask (or an address)
    workers = 2                                        # optional: processes (default: every core)

    [grid]                                             # crossed; keys of the vehicle file
    battery_energy_max_kwh = [0.6, 1.2, 2.4]
    egu_power_max_kw = [140, 160, 180]

(``[[cases]]`` tables instead of ``[grid]`` give an explicit list; ``eps_mps`` and
``max_iterations`` set the SCP stopping rule.) Relative paths resolve against the TOML
file's folder. Writes ``DIR/results.csv`` (a row appended as each case finishes; run the
same command again to resume), ``DIR/results.parquet`` (with pyarrow), ``DIR/fuel.png``
(fuel against each swept parameter, one line per route) and, for two swept parameters,
``DIR/fuel_heatmap.png``. Exit status: 0 when every case is optimal and verified, 2 when
some case is not (its row says why), 1 on bad input.
"""

from __future__ import annotations

import signal
import sys
from pathlib import Path


def add_parser(subparsers):
    p = subparsers.add_parser("sweep", help="component-sizing sweep: vehicle parameter grid x routes, resumable",
                              description="A component-sizing sweep from a TOML file: every vehicle of its grid on "
                                          "every route, a row of DIR/results.csv as each case finishes; the same "
                                          "command resumes.")
    p.add_argument("file", metavar="SWEEP.toml", help="sweep file: routes, ds, optional vehicle, [grid]")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder; results.csv grows as cases finish, the same --out resumes")
    p.add_argument("--workers", type=int, metavar="N", help="worker processes (default: every core; 0: this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster: scheduler address, or 'local-cluster' to start one here")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (it is shown only when stderr is a terminal) and no report")
    p.set_defaults(func=run)
    return p


def _terminate(signum, frame):
    raise KeyboardInterrupt


def run(args) -> int:
    from ..apps.sweep import (
        RESULTS_CSV, RESULTS_PARQUET, as_records, expand_cases, load_sweep_file, parameter_keys, sweep,
    )
    from ..io.out_dir import check_out_dir
    from ..io.provenance import file_record, produced_by
    from .options import check_workers
    from ..io import preload
    from .progress import wanted

    check_workers(args.workers)
    check_out_dir(args.out, writes="sweep")  # before the sweep file: as run and size do

    try:
        previous = signal.signal(signal.SIGTERM, _terminate)  # clean up the workers on SIGTERM too
    except ValueError:  # not the main thread
        previous = None
    out = Path(args.out)
    try:
        spec = load_sweep_file(args.file)
        if args.workers is not None:
            spec["workers"] = args.workers
        if args.scheduler is not None:
            spec["scheduler"] = args.scheduler
        started_by = produced_by(args.argv, sweep_file=file_record(args.file))
        if spec.get("workers") != 0 and "scheduler" not in spec:  # while this process only waits for its workers
            preload.start(preload.FIGURES, preload.PARQUET)  # not pandas: sweep/parquet.py
        table = sweep(**spec, out=out, progress=wanted(args), started_by=started_by)  # a bar only on a terminal
        from ..io.sweep_plots import plot_sweep  # matplotlib: once the cases are done (they need it not)
        written = [out / RESULTS_CSV] + ([out / RESULTS_PARQUET] if (out / RESULTS_PARQUET).exists() else [])
        written += plot_sweep(table, parameter_keys(expand_cases(spec["params"])), out)
    except KeyboardInterrupt:
        print(f"socp: interrupted; finished cases are in {out / RESULTS_CSV}; run the same command to resume",
              file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    rows = as_records(table)
    bad = [r for r in rows if r.get("status") != "optimal"]
    if not args.quiet:
        counts: dict[str, int] = {}
        for r in bad:
            counts[r["status"]] = counts.get(r["status"], 0) + 1
        detail = ", ".join(f"{v} {k}" for k, v in counts.items())
        print(f"{len(rows)} cases: {len(rows) - len(bad)} optimal" + (f", {detail}" if bad else ""))
        print("Wrote " + ", ".join(str(p) for p in written))
    return 2 if bad else 0
