"""``socp validate-dp [ROUTE.toml] [--ds M] [--json] [--n-speed N] [--n-battery N] [--battery-range-kwh E] [--vehicle FILE] [--quiet]``.

Solves a short route twice, by SCP on the convexified problem and by dynamic programming
on the original one (:func:`socp.apps.dp.compare`), for any powertrain, and prints both
values of the powertrain's own objective (fuel MJ, hydrogen kg, battery energy kWh, energy
cost EUR; each the exact re-evaluation of its own speed profile), the gap, the DP grid
sizes and both run times. Without a route it uses the built-in two-interval ``dp_line``
(``model/lines/dp_line.toml``). Exit code 0 when both results pass the exact verification,
2 otherwise.
"""

from __future__ import annotations

import json
import math
import sys

from ..defaults import DEFAULT_DS_M
from .options import load_vehicle_option, quiet_option, vehicle_option


def add_parser(subparsers):
    from ..apps.dp.grid import DEFAULT_N_BATTERY, DEFAULT_N_SPEED

    p = subparsers.add_parser(
        "validate-dp", help="compare the SCP optimum with a dynamic-programming solution of the original problem",
        description="Solve a short route (1-3 intervals) by SCP and by dynamic programming on the exact, "
                    "non-convexified model; print both values of the powertrain's objective (fuel, hydrogen, "
                    "battery energy or energy cost), the gap, grid sizes and run times.",
        parents=[vehicle_option(), quiet_option()])
    p.add_argument("route", nargs="?", help="route TOML file (default: the built-in 2-interval dp_line, 1.2 km)")
    p.add_argument("--ds", type=float, default=DEFAULT_DS_M,
                   help=f"node spacing in metres, for both solvers (default {DEFAULT_DS_M:g})")
    p.add_argument("--json", action="store_true", help="print the comparison as JSON")
    p.add_argument("--n-speed", type=int, default=DEFAULT_N_SPEED,
                   help=f"DP speed levels from 0 to the top speed limit (default {DEFAULT_N_SPEED})")
    p.add_argument("--n-battery", type=int, default=DEFAULT_N_BATTERY,
                   help=f"DP battery-energy grid points, odd (default {DEFAULT_N_BATTERY}; unused where the DP "
                        "needs no battery state)")
    p.add_argument("--battery-range-kwh", type=float, default=None,
                   help="DP battery grid: its half-width on a charge-sustaining bus (default half the window, at "
                        "most what the battery can move), else how far it reaches from the start charge (default "
                        "what the battery can move), in kWh")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..model import InputError, line_path, load_route
    from ..model.units import KWH_J

    from ..apps.dp import compare, needs_battery_state
    from ..errors import InfeasibleError
    from ..io.report import dp_comparison_text
    from .messages import add_hints
    from .progress import Progress, wanted

    if args.n_speed < 3:
        raise InputError(f"--n-speed must be >= 3, got {args.n_speed}")
    if args.n_battery < 3 or args.n_battery % 2 == 0:
        raise InputError(f"--n-battery must be odd and >= 3 (0 must be a grid point), got {args.n_battery}")
    range_kwh = args.battery_range_kwh
    if range_kwh is not None and not (math.isfinite(range_kwh) and range_kwh > 0):
        raise InputError(f"--battery-range-kwh must be a number > 0 (kWh), got {range_kwh:g}")
    route = load_route(args.route) if args.route else load_route(line_path("dp_line"))
    vehicle = load_vehicle_option(args.vehicle)
    if route.n_intervals > 3:
        print(f"socp: validate-dp: {route.n_intervals} intervals; the DP is meant for 1-3 and may take long",
              file=sys.stderr)
    with Progress(wanted(args), "socp validate-dp") as progress:
        # compare() runs both solvers in one call: one stage line, the elapsed time ticking
        states = (f"{args.n_speed} speed levels x {args.n_battery} battery points"
                  if needs_battery_state(route, vehicle, args.ds) else f"{args.n_speed} speed levels, speed only")
        progress.say(f"SCP, then DP ({states})")
        try:
            out = compare(route, vehicle, args.ds, args.n_speed, args.n_battery,
                          None if range_kwh is None else range_kwh * KWH_J)
        except InfeasibleError as exc:
            raise add_hints(exc, args.ds, route) from None
    print(json.dumps(out, indent=2) if args.json else dp_comparison_text(out))
    if not out["ok"]:
        print("socp: validate-dp: a result did not pass the exact verification", file=sys.stderr)
        return 2
    return 0
