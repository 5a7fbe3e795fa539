"""The DP check: a route solved by SCP on the convexified problem and by DP on the original
one, compared on the powertrain's own objective (``socp validate-dp`` prints it)."""

from __future__ import annotations

from ..solve import solve
from ...model import Route, Vehicle
from .grid import DEFAULT_N_BATTERY, DEFAULT_N_SPEED
from .solve import solve_dp, warm_up


def compare(route: Route, vehicle: Vehicle, ds: float, n_speed: int = DEFAULT_N_SPEED,
            n_battery: int = DEFAULT_N_BATTERY, battery_range_j: float | None = None) -> dict:
    """``route`` solved by SCP on the convexified problem and by DP on the original one, and
    the two compared on the powertrain's own objective (its headline figure: fuel MJ,
    hydrogen kg, battery energy kWh, energy cost EUR; gaps in % of the SCP's), with run
    times: a JSON-ready dict, as ``socp validate-dp --json`` prints it."""
    # both solvers are timed warm: numba compilation (or its cache load) is not run time
    warm_up()
    solve(route, vehicle, ds=ds)
    scp = solve(route, vehicle, ds=ds)
    scp_summary = scp.summary()
    dp = solve_dp(route, vehicle, ds, n_speed=n_speed, n_battery=n_battery, battery_range_j=battery_range_j)
    dps = dp.summary()
    key = dp.objective_key
    scp_objective = float(scp_summary.get(key, float("nan")))
    gap = lambda x: 100.0 * (x - scp_objective) / scp_objective  # noqa: E731
    return {
        "route": route.name,
        "distance_m": route.length_m,
        "intervals": int(route.n_intervals),
        "ds_m": dp.ds_m,
        "nodes": dp.n_nodes,
        "powertrain": vehicle.powertrain,
        "objective": {"label": dp.objective_label, "key": key, "unit": dp.objective_unit},
        "scp": {"objective": scp_objective, "fuel_mj": scp_summary.get("fuel_mj"), "status": scp.status,
                "verified": scp.verified, "iterations": scp.iterations,
                "interval_times_s": scp_summary["interval_times_s"], "run_time_s": scp.solve_time_s},
        "dp": dps,
        "gap_percent": gap(dp.objective),
        "gap_own_split_percent": gap(dp.objective_own_split),
        "gap_stretched_percent": gap(dp.objective_stretched),
        "run_time_ratio_dp_over_scp": dp.run_time_s / scp.solve_time_s,
        "ok": bool(scp.ok and dp.verified and dp.stretched_verified),
    }


__all__ = ["compare"]
