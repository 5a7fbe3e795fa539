"""``socp run [ROUTE.toml]``: solve a route, print the table (or JSON), write the files."""

from __future__ import annotations

import sys
from pathlib import Path

from .options import solve_options, vehicle_option


def add_parser(subparsers):
    p = subparsers.add_parser("run", help="solve a route (default: the built-in 28-stop bus line)",
                              parents=[solve_options(), vehicle_option()])
    p.add_argument("route", nargs="?", help="route TOML file (default: built-in example line)")
    p.add_argument("--json", action="store_true", help="print the summary JSON to stdout instead of the table")
    p.add_argument("--eps", type=float, default=1e-3, help="SCP stopping tolerance, eq. (25), m/s (default 1e-3)")
    p.add_argument("--no-plot", action="store_true", help="do not write the figure")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..model import Vehicle, builtin_route, load_route, load_vehicle

    from ..core.api import solve
    from ..io.outputs import write_outputs
    from ..io.report import summary_json, summary_text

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
