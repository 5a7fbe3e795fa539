"""``socp day DAY.toml``: a day of trips as one optimisation, with its chargers; ``--min-charger``
finds the smallest power every charger of the day can have in common."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from .options import eps_option, load_vehicle_option, provenance, quiet_option, vehicle_option


def add_parser(subparsers):
    p = subparsers.add_parser("day", help="a day of trips (a block, with layovers and chargers) as one optimisation",
                              parents=[eps_option(), vehicle_option(), quiet_option()])
    p.add_argument("day", metavar="DAY.toml", help="day file: trips (route files, bundled lines or cycles), repeat, "
                                                   "layovers, chargers")
    p.add_argument("--ds", type=float, help="node spacing in metres (default: the day file's ds, else 10)")
    p.add_argument("--out", default="socp-out",
                   help="output folder (default ./socp-out); socp's files of an earlier run or day there are replaced")
    p.add_argument("--max-iter", type=int, default=20, help="maximum SCP iterations (default 20)")
    p.add_argument("--min-charger", action="store_true",
                   help="the smallest power every charger of the day can have in common for the day to be feasible "
                        "(one more variable of the convex problem); the day is driven at it")
    p.add_argument("--charger-kw", type=float, metavar="KW",
                   help="every charger of the day (a layover's or a stop's with charger_kw > 0) at this power "
                        "(0: none)")
    p.add_argument("--trip-time", action="store_true",
                   help="print the day's solve time against the first trip's solved alone")
    p.add_argument("--json", action="store_true", help="print the summary JSON to stdout instead of the table")
    p.add_argument("--no-plot", action="store_true", help="do not write day.png")
    p.set_defaults(func=run)
    return p


def _check(args) -> None:
    from ..model import InputError

    for option, value, unit in (("--ds", args.ds, "m"), ("--eps", args.eps, "m/s")):
        if value is not None and not (value > 0 and math.isfinite(value)):
            raise InputError(f"{option} must be a number > 0 ({unit}), got {value:g}")
    if args.charger_kw is not None and not (args.charger_kw >= 0 and math.isfinite(args.charger_kw)):
        raise InputError(f"--charger-kw must be a number >= 0 (kW; 0: no charger), got {args.charger_kw:g}")
    if args.max_iter < 1:
        raise InputError(f"--max-iter must be an integer >= 1 (SCP iterations), got {args.max_iter}")
    if args.min_charger and args.charger_kw is not None:
        raise InputError("--min-charger finds the chargers' power; leave out --charger-kw")


def run(args) -> int:
    from ..model.day import load_day

    from ..apps.day import solve_day
    from ..io.day import day_text, write_day_outputs
    from ..io.out_dir import check_out_dir
    from ..io.provenance import file_record
    from ..io.report import summary_json, written_text
    from .progress import Progress, wanted

    _check(args)
    out = check_out_dir(args.out)
    day = load_day(args.day)
    vehicle = load_vehicle_option(args.vehicle) if args.vehicle is not None else day.vehicle
    with Progress(wanted(args), "socp day") as progress:
        dr = solve_day(day, vehicle, args.ds, charger_kw=args.charger_kw, min_charger=args.min_charger,
                       eps_mps=args.eps, max_iterations=args.max_iter, one_trip=args.trip_time, progress=progress)
        progress.say("writing the files")
        summary = dr.summary()
        summary.update(provenance(args, dr.result.vehicle, day=file_record(Path(args.day), name=day.name),
                                  ds_m=float(dr.result.grid.ds_m.mean()), eps_mps=args.eps,
                                  max_iterations=args.max_iter, min_charger=args.min_charger,
                                  charger_kw=args.charger_kw))
        removed: list[Path] = []
        written = write_day_outputs(dr, out, plot=not args.no_plot, summary=summary, removed=removed)
    if args.json:
        print(summary_json(dr.result, summary))
    else:
        print(day_text(dr, summary))
        print("\n" + written_text(written, removed))
    if not dr.ok:
        print(f"socp: day is {dr.result.status}", file=sys.stderr)
        return 2
    return 0
