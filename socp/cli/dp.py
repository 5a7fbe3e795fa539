"""``socp validate-dp [ROUTE.toml] [--ds M] [--json] [--n-speed N] [--n-battery N]``.

Solves a short route twice, by SCP on the convexified problem (``socp.solve``) and by
dynamic programming on the original one (``socp.dp.solve_dp``), and prints both fuels
(each the exact re-evaluation of its own speed profile), the gap, the DP grid sizes and
both run times. Without a route it uses the built-in two-interval ``dp_line``
(``model/lines/dp_line.toml``). ``add_parser(subparsers)`` registers the subcommand,
``run(args)`` executes it: exit code 0 when both results pass the exact verification,
2 otherwise (errors of the package are left to the caller's one-line handler).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path



def add_parser(subparsers):
    from ..apps.dp import DEFAULT_N_BATTERY, DEFAULT_N_SPEED

    p = subparsers.add_parser(
        "validate-dp", help="compare the SCP optimum with a dynamic-programming solution of the original problem",
        description="Solve a short route (1-3 intervals) by SCP and by dynamic programming on the exact, "
                    "non-convexified model; print both fuels, the gap, grid sizes and run times.")
    p.add_argument("route", nargs="?", help="route TOML file (default: the built-in 2-interval dp_line, 1.2 km)")
    p.add_argument("--ds", type=float, default=10.0, help="node spacing in metres, for both solvers (default 10)")
    p.add_argument("--json", action="store_true", help="print the comparison as JSON")
    p.add_argument("--n-speed", type=int, default=DEFAULT_N_SPEED,
                   help=f"DP speed levels from 0 to the top speed limit (default {DEFAULT_N_SPEED})")
    p.add_argument("--n-battery", type=int, default=DEFAULT_N_BATTERY,
                   help=f"DP battery-energy grid points, odd (default {DEFAULT_N_BATTERY})")
    p.add_argument("--vehicle", help="vehicle TOML file (any subset of the parameters; the rest default)")
    return p


def compare(route, vehicle, ds: float, n_speed: int, n_battery: int) -> dict:
    """Both solves and the comparison, as a JSON-ready dict."""
    import socp

    from ..apps.dp import solve_dp, warm_up

    # both solvers are timed warm: numba compilation (or its cache load) is not run time
    warm_up()
    socp.solve(route, vehicle, ds=ds)
    scp = socp.solve(route, vehicle, ds=ds)
    scp_summary = scp.summary()
    dp = solve_dp(route, vehicle, ds, n_speed=n_speed, n_battery=n_battery)
    dps = dp.summary()
    scp_fuel = scp_summary.get("fuel_mj", float("nan"))
    return {
        "route": route.name,
        "distance_m": route.length_m,
        "intervals": int(route.n_intervals),
        "ds_m": dp.ds_m,
        "nodes": dp.n_nodes,
        "scp": {"fuel_mj": scp_fuel, "status": scp.status, "verified": scp.verified, "iterations": scp.iterations,
                "interval_times_s": scp_summary["interval_times_s"], "run_time_s": scp.solve_time_s},
        "dp": dps,
        "gap_percent": 100.0 * (dp.fuel_mj - scp_fuel) / scp_fuel,
        "gap_own_split_percent": 100.0 * (dp.fuel_own_split_mj - scp_fuel) / scp_fuel,
        "gap_stretched_percent": 100.0 * (dp.fuel_stretched_mj - scp_fuel) / scp_fuel,
        "run_time_ratio_dp_over_scp": dp.run_time_s / scp.solve_time_s,
        "ok": bool(scp.ok and dp.verified and dp.stretched_verified),
    }


def text(out: dict) -> str:
    scp, dp = out["scp"], out["dp"]
    yes = lambda b: "yes" if b else "NO"  # noqa: E731
    lines = [
        f"{out['route']}: {out['distance_m']:.0f} m, {out['intervals']} interval(s), ds {out['ds_m']:.2f} m, {out['nodes']} nodes",
        "",
        f"{'':34s}{'fuel (MJ)':>11s}{'run time (s)':>14s}{'verified':>10s}",
        f"{'SCP, convexified (exact re-eval.)':34s}{scp['fuel_mj']:11.4f}{scp['run_time_s']:14.2f}{yes(scp['verified']):>10s}",
        f"{'DP, original model (exact split)':34s}{dp['fuel_mj']:11.4f}{dp['run_time_s']:14.2f}{yes(dp['verified']):>10s}",
        f"{'DP, its own power split':34s}{dp['fuel_own_split_mj']:11.4f}{'':14s}{yes(dp['own_split_verified']):>10s}",
        f"{'DP profile stretched to budgets':34s}{dp['fuel_stretched_mj']:11.4f}{'':14s}{yes(dp['stretched_verified']):>10s}",
        "",
        f"gap DP - SCP: {out['gap_percent']:+.3f} % of the SCP fuel (own split {out['gap_own_split_percent']:+.3f} %, "
        f"stretched {out['gap_stretched_percent']:+.3f} %)",
        f"DP grid: {dp['n_speed']} speed levels (up to {dp['max_levels_per_node']} per node), "
        f"{dp['n_battery']} battery points ({dp['battery_step_kj']:.1f} kJ apart over +-{dp['battery_range_kwh']:.2f} kWh), "
        f"{dp['n_dp_solves']} DP passes",
        f"DP time slack per interval: {', '.join(f'{s:.3f}' for s in dp['slack_s'])} s "
        f"(multipliers {', '.join(f'{m:.1f}' for m in dp['mu_kw'])} kW; first-order fuel cost {dp['slack_fuel_mj']:.4f} MJ)",
        f"run time DP / SCP: {out['run_time_ratio_dp_over_scp']:.0f}x",
    ]
    return "\n".join(lines)


def run(args) -> int:
    from ..model import InputError, Vehicle, line_path, load_route, load_vehicle

    if args.n_speed < 3:
        raise InputError(f"--n-speed must be >= 3, got {args.n_speed}")
    if args.n_battery < 3 or args.n_battery % 2 == 0:
        raise InputError(f"--n-battery must be odd and >= 3 (0 must be a grid point), got {args.n_battery}")
    route = load_route(args.route) if args.route else load_route(line_path("dp_line"))
    vehicle = load_vehicle(args.vehicle) if getattr(args, "vehicle", None) else Vehicle()
    if route.n_intervals > 3:
        print(f"socp: validate-dp: {route.n_intervals} intervals; the DP is meant for 1-3 and may take long",
              file=sys.stderr)
    out = compare(route, vehicle, args.ds, args.n_speed, args.n_battery)
    print(json.dumps(out, indent=2) if args.json else text(out))
    if not out["ok"]:
        print("socp: validate-dp: a result did not pass the exact verification", file=sys.stderr)
        return 2
    return 0
