"""``socp validate-dp [ROUTE.toml] [--ds M] [--json] [--n-speed N] [--n-battery N] [--vehicle FILE] [--quiet]``.

Solves a short route twice, by SCP on the convexified problem and by dynamic programming
on the original one (:func:`socp.apps.dp.compare`), and prints both fuels (each the exact
re-evaluation of its own speed profile), the gap, the DP grid sizes and both run times.
Without a route it uses the built-in two-interval ``dp_line`` (``model/lines/dp_line.toml``).
Exit code 0 when both results pass the exact verification, 2 otherwise.
"""

from __future__ import annotations

import json
import sys

from .options import load_vehicle_option, quiet_option, vehicle_option


def add_parser(subparsers):
    from ..apps.dp import DEFAULT_N_BATTERY, DEFAULT_N_SPEED

    p = subparsers.add_parser(
        "validate-dp", help="compare the SCP optimum with a dynamic-programming solution of the original problem",
        description="Solve a short route (1-3 intervals) by SCP and by dynamic programming on the exact, "
                    "non-convexified model; print both fuels, the gap, grid sizes and run times.",
        parents=[vehicle_option(), quiet_option()])
    p.add_argument("route", nargs="?", help="route TOML file (default: the built-in 2-interval dp_line, 1.2 km)")
    p.add_argument("--ds", type=float, default=10.0, help="node spacing in metres, for both solvers (default 10)")
    p.add_argument("--json", action="store_true", help="print the comparison as JSON")
    p.add_argument("--n-speed", type=int, default=DEFAULT_N_SPEED,
                   help=f"DP speed levels from 0 to the top speed limit (default {DEFAULT_N_SPEED})")
    p.add_argument("--n-battery", type=int, default=DEFAULT_N_BATTERY,
                   help=f"DP battery-energy grid points, odd (default {DEFAULT_N_BATTERY})")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..model import InputError, line_path, load_route

    from ..apps.dp import compare
    from ..errors import InfeasibleError
    from ..io.report import dp_comparison_text
    from .messages import add_hints
    from .progress import Progress, wanted

    if args.n_speed < 3:
        raise InputError(f"--n-speed must be >= 3, got {args.n_speed}")
    if args.n_battery < 3 or args.n_battery % 2 == 0:
        raise InputError(f"--n-battery must be odd and >= 3 (0 must be a grid point), got {args.n_battery}")
    route = load_route(args.route) if args.route else load_route(line_path("dp_line"))
    vehicle = load_vehicle_option(args.vehicle)
    if route.n_intervals > 3:
        print(f"socp: validate-dp: {route.n_intervals} intervals; the DP is meant for 1-3 and may take long",
              file=sys.stderr)
    with Progress(wanted(args), "socp validate-dp") as progress:
        # compare() runs both solvers in one call: one stage line, the elapsed time ticking
        progress.say(f"SCP, then DP ({args.n_speed} speed levels x {args.n_battery} battery points)")
        try:
            out = compare(route, vehicle, args.ds, args.n_speed, args.n_battery)
        except InfeasibleError as exc:
            raise add_hints(exc, args.ds, route) from None
    print(json.dumps(out, indent=2) if args.json else dp_comparison_text(out))
    if not out["ok"]:
        print("socp: validate-dp: a result did not pass the exact verification", file=sys.stderr)
        return 2
    return 0
