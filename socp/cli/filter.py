"""``socp filter CYCLE...``: a drivable cycle out of recorded ones, proven by backward simulation."""

from __future__ import annotations

import sys
from pathlib import Path

from .options import (
    check_solve_numbers, eps_option, load_vehicle_option, provenance, quiet_option, solve_options, vehicle_option,
)


def add_parser(subparsers):
    p = subparsers.add_parser("filter", help="filter recorded cycle(s): a drivable cycle out, proven by backward simulation",
                              parents=[solve_options(), eps_option(), vehicle_option(), quiet_option()])
    p.add_argument("cycles", nargs="+", metavar="CYCLE", help="cycle CSV (time_s,speed_kmh) or bundled cycle name; several = runs of one line")
    p.add_argument("--stops", help="CSV stop_position_m,dwell_s: only these are stops")
    p.add_argument("--signals", help="CSV signal_position_m,t_first_green_s,green_s,red_s: pass each on green "
                                     "(times on the cycle's clock; the timetable is then the cycle's own)")
    p.add_argument("--json", action="store_true", help="print the summary JSON to stdout")
    p.add_argument("--speed-margin-kmh", type=float, default=5.0, help="added to the speed envelope (default 5)")
    p.add_argument("--envelope-m", type=float, default=25.0, help="window of the speed envelope (default 25 m)")
    p.add_argument("--grade-window-m", type=float, default=50.0,
                   help="a cycle's altitude is smoothed over this distance before it becomes a grade (default 50 m)")
    p.add_argument("--speed-cap-kmh", type=float, help="legal speed limit capping the envelope")
    p.add_argument("--time-margin", type=float, default=0.02,
                   help="relative slack on each interval's duration (default 0.02; 0 = the cycle's own times; "
                        "not applied with --signals)")
    p.add_argument("--budget-quantile", type=float, help="several runs: budget = this quantile of their durations (default: mean)")
    p.add_argument("--standstill-kmh", type=float, default=1.0, help="speed below which the vehicle stands (default 1)")
    p.add_argument("--min-standstill-s", type=float, default=2.0, help="shortest standstill that is a stop (default 2 s)")
    p.add_argument("--stretch", action="store_true",
                   help="relax budgets the vehicle cannot meet to its minimum time (+1 %%) instead of failing")
    p.add_argument("--no-plot", action="store_true", help="do not write the figures")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    import dataclasses

    from ..model import CycleOptions, bundled_cycles, cycles_to_route, read_signals, read_stops, resolve_cycle

    from ..apps.filtering import filter_cycles
    from ..errors import InfeasibleError
    from ..io.out_dir import check_out_dir
    from ..io.outputs import write_filter_outputs
    from ..io.provenance import file_record
    from ..io.report import filter_text, summary_json, written_text
    from .messages import add_hints
    from .progress import Progress, wanted

    check_solve_numbers(args)
    opts = CycleOptions(
        standstill_kmh=args.standstill_kmh, min_standstill_s=args.min_standstill_s, envelope_m=args.envelope_m,
        grade_window_m=args.grade_window_m,
        speed_margin_kmh=args.speed_margin_kmh, speed_cap_kmh=args.speed_cap_kmh, time_margin=args.time_margin,
        budget_quantile=args.budget_quantile,
    )
    out = check_out_dir(args.out)
    cycles = [resolve_cycle(c) for c in args.cycles]
    stops, dwell = read_stops(args.stops) if args.stops else (None, None)
    signals = read_signals(args.signals) if args.signals else None
    vehicle = load_vehicle_option(args.vehicle)
    with Progress(wanted(args), "socp filter") as progress:
        try:
            fr = filter_cycles(cycles, vehicle, ds=args.ds, stop_positions_m=stops, stop_dwell_s=dwell, options=opts,
                               signals=signals, stretch=args.stretch, eps_mps=args.eps, max_iterations=args.max_iter,
                               progress=progress, summary_ahead=True)  # the summary below wants it all
        except InfeasibleError as exc:
            route = cycles_to_route(cycles, stops, dwell, opts, signals=signals).route  # where the grid's segments lie
            raise add_hints(exc, args.ds, route, stretch=not args.stretch) from None
        progress.say("writing the files")
        bundled = bundled_cycles()
        summary = fr.summary()
        summary.update(provenance(
            args, vehicle, cycles=[file_record(bundled.get(c, c), name=cycle.name) for c, cycle in zip(args.cycles, cycles)],
            stops=file_record(args.stops) if args.stops else None,
            signals=file_record(args.signals) if args.signals else None, cycle_options=dataclasses.asdict(opts),
            stretch=args.stretch, ds_m=args.ds, eps_mps=args.eps, max_iterations=args.max_iter))
        removed: list[Path] = []
        written = write_filter_outputs(fr, out, plot=not args.no_plot, summary=summary, removed=removed, cycle_format=args.cycle_format)
    if args.json:
        print(summary_json(fr.result, summary))
    else:
        print(filter_text(fr))
        print("\n" + written_text(written, removed))
    if not (fr.result.ok and fr.filtered_report.followable):
        print(f"socp: result is {fr.result.status}; filtered cycle "
              f"{'followable' if fr.filtered_report.followable else 'NOT followable'}", file=sys.stderr)
        return 2
    return 0
