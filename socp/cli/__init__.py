"""Command line: ``socp run``, ``socp filter``, ``socp cycles`` (see ``socp --help``).

A thin layer over the public API: errors of the package become a one-line message and
exit code 1; a result that is not converged and verified exits with 2."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="socp", description="Filter driving cycles for electrified vehicles by convex optimisation.")
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="solve a route (default: the built-in 28-stop bus line)")
    run.add_argument("route", nargs="?", help="route TOML file (default: built-in example line)")
    run.add_argument("--ds", type=float, default=10.0, help="node spacing in metres (default 10)")
    run.add_argument("--out", default="socp-out", help="output directory (default ./socp-out)")
    run.add_argument("--json", action="store_true", help="print the summary JSON to stdout instead of the table")
    run.add_argument("--vehicle", help="vehicle TOML file (any subset of the parameters; the rest default)")
    run.add_argument("--eps", type=float, default=1e-3, help="SCP stopping tolerance, eq. (25), m/s (default 1e-3)")
    run.add_argument("--max-iter", type=int, default=20, help="maximum SCP iterations (default 20)")
    run.add_argument("--no-plot", action="store_true", help="do not write the figure")

    flt = sub.add_parser("filter", help="filter recorded cycle(s): a drivable cycle out, proven by backward simulation")
    flt.add_argument("cycles", nargs="+", metavar="CYCLE", help="cycle CSV (time_s,speed_kmh) or bundled cycle name; several = runs of one line")
    flt.add_argument("--stops", help="CSV stop_position_m,dwell_s: only these are stops")
    flt.add_argument("--vehicle", help="vehicle TOML file")
    flt.add_argument("--ds", type=float, default=10.0, help="node spacing in metres (default 10)")
    flt.add_argument("--out", default="socp-out", help="output directory (default ./socp-out)")
    flt.add_argument("--json", action="store_true", help="print the summary JSON to stdout")
    flt.add_argument("--speed-margin-kmh", type=float, default=5.0, help="added to the speed envelope (default 5)")
    flt.add_argument("--envelope-m", type=float, default=25.0, help="window of the speed envelope (default 25 m)")
    flt.add_argument("--speed-cap-kmh", type=float, help="legal speed limit capping the envelope")
    flt.add_argument("--time-margin", type=float, default=0.02,
                     help="relative slack on each interval's duration (default 0.02; 0 = the cycle's own times)")
    flt.add_argument("--budget-quantile", type=float, help="several runs: budget = this quantile of their durations (default: mean)")
    flt.add_argument("--standstill-kmh", type=float, default=1.0, help="speed below which the vehicle stands (default 1)")
    flt.add_argument("--min-standstill-s", type=float, default=2.0, help="shortest standstill that is a stop (default 2 s)")
    flt.add_argument("--stretch", action="store_true",
                     help="relax budgets the vehicle cannot meet to its minimum time (+1 %%) instead of failing")
    flt.add_argument("--eps", type=float, default=1e-3, help="SCP stopping tolerance, m/s (default 1e-3)")
    flt.add_argument("--max-iter", type=int, default=20, help="maximum SCP iterations (default 20)")
    flt.add_argument("--no-plot", action="store_true", help="do not write the figures")

    sub.add_parser("cycles", help="list the bundled driving cycles")

    from . import dp as cli_dp, sweep as cli_sweep  # their options live with them

    cli_sweep.add_parser(sub)
    cli_dp.add_parser(sub)
    return p


def _run(args) -> int:
    from ..model import builtin_route, load_route, load_vehicle, Vehicle

    from ..core.api import solve
    from ..io.report import summary_json, summary_text, write_outputs

    route = load_route(args.route) if args.route else builtin_route()
    vehicle = load_vehicle(args.vehicle) if args.vehicle else Vehicle()
    result = solve(route, vehicle, ds=args.ds, eps_mps=args.eps, max_iterations=args.max_iter)
    written = write_outputs(result, Path(args.out), plot=not args.no_plot)
    if args.json:
        print(summary_json(result))
    else:
        print(summary_text(result))
        print("\nWrote " + ", ".join(str(p) for p in written))
    if not result.ok:
        print(f"socp: result is {result.status}", file=sys.stderr)
        return 2
    return 0


def _filter(args) -> int:
    from ..model import CycleOptions, Vehicle, load_vehicle, read_stops, resolve_cycle

    from ..apps.filtering import filter_cycles
    from ..io.report import filter_text, summary_json, write_filter_outputs

    opts = CycleOptions(
        standstill_kmh=args.standstill_kmh, min_standstill_s=args.min_standstill_s, envelope_m=args.envelope_m,
        speed_margin_kmh=args.speed_margin_kmh, speed_cap_kmh=args.speed_cap_kmh, time_margin=args.time_margin,
        budget_quantile=args.budget_quantile,
    )
    cycles = [resolve_cycle(c) for c in args.cycles]
    stops, dwell = read_stops(args.stops) if args.stops else (None, None)
    vehicle = load_vehicle(args.vehicle) if args.vehicle else Vehicle()
    fr = filter_cycles(cycles, vehicle, ds=args.ds, stop_positions_m=stops, stop_dwell_s=dwell, options=opts,
                       stretch=args.stretch, eps_mps=args.eps, max_iterations=args.max_iter)
    written = write_filter_outputs(fr, Path(args.out), plot=not args.no_plot)
    if args.json:
        print(summary_json(fr.result, fr.summary()))
    else:
        print(filter_text(fr))
        print("\nWrote " + ", ".join(str(p) for p in written))
    if not (fr.result.ok and fr.filtered_report.followable):
        print(f"socp: result is {fr.result.status}; filtered cycle "
              f"{'followable' if fr.filtered_report.followable else 'NOT followable'}", file=sys.stderr)
        return 2
    return 0


def _cycles() -> int:
    from ..model import CycleOptions, bundled_cycles, read_cycle
    from ..model.cycle import detect_stops

    print(f"{'name':<22}{'duration s':>11}{'distance km':>13}{'stops':>7}{'max km/h':>10}")
    for name, path in bundled_cycles().items():
        c = read_cycle(path)
        stops = detect_stops(c, CycleOptions()).position_m.size - 2
        print(f"{name:<22}{c.duration_s:>11.0f}{c.distance_m[-1] / 1e3:>13.3f}{stops:>7}{c.speed_mps.max() * 3.6:>10.1f}")
    print("\nProvenance and licences: model/cycles/PROVENANCE.md in the installed package.")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from ..model import InputError

    from ..errors import SocpError

    try:
        if args.command == "run":
            return _run(args)
        if args.command == "filter":
            return _filter(args)
        if args.command == "cycles":
            return _cycles()
        if args.command == "sweep":
            from . import sweep as cli_sweep

            return cli_sweep.run(args)
        if args.command == "validate-dp":
            from . import dp as cli_dp

            return cli_dp.run(args)
    except (InputError, SocpError) as exc:
        print(f"socp: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("socp: interrupted", file=sys.stderr)
        return 130
    return 1


if __name__ == "__main__":
    sys.exit(main())
