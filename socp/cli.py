"""Command line: ``socp run [ROUTE.toml] [--ds M] [--out DIR] [--json] [--vehicle FILE]``."""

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
    return p


def _run(args) -> int:
    from model import builtin_route, load_route, load_vehicle, Vehicle

    from .api import solve
    from .report import summary_json, summary_text, write_outputs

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


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    from model import InputError

    from .errors import SocpError

    try:
        if args.command == "run":
            return _run(args)
    except (InputError, SocpError) as exc:
        print(f"socp: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("socp: interrupted", file=sys.stderr)
        return 130
    return 1


if __name__ == "__main__":
    sys.exit(main())
