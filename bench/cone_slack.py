"""Battery-loss cone slack of reported results (issue: phantom loss at a braking segment).

For each run: the largest and the total slack of the power balance
``supply + F_B >= demand(F_M) + aux + R v F_B^2 / V^2`` at each segment's faster node
(the relaxed cone of docs/method.md section 6, as socp/core/verify.py checks it), and the
reported braking energy. Run: python bench/cone_slack.py [--quick]
"""

from __future__ import annotations

import sys
import time

import numpy as np

import socp
from socp.core import evaluate


def untightened(res):
    """The reported profile re-driven as before tight_split.py: Clarabel's split as it lands."""
    return evaluate.evaluate_profile(res.grid, res.vehicle, res.optimum.v_mps, tighten=False)


def line(ev, grid, vehicle) -> str:
    s = ev.verification.balance_slack_n
    fig = evaluate.figures(grid, vehicle, ev)
    return (f"max slack {s.max():8.2f} N ({np.max(s * np.maximum(ev.v_mps[:-1], ev.v_mps[1:])):8.1f} W), "
            f"total {np.sum(s * grid.ds_m) / 3.6e3:7.3f} Wh, braking {fig['braking_energy_kwh']:.6f} kWh, "
            f"verified {ev.verified}")

from socp.model import resolve_cycle

EXAMPLES = "examples/vehicles/"


def report(name: str, res) -> None:
    before = untightened(res)
    fuel = before.verification.fuel_j, res.optimum.verification.fuel_j
    same = np.array_equal(before.f_b_n, res.optimum.f_b_n) and fuel[0] == fuel[1]
    print(f"{name}: ok={res.ok}\n  Clarabel's split: {line(before, res.grid, res.vehicle)}\n"
          f"  reported:         {line(res.optimum, res.grid, res.vehicle)}\n"
          f"  F_B and fuel identical: {same} (fuel {fuel[1] / 1e6:.9f} MJ)", flush=True)


def main(quick: bool) -> None:
    from socp.apps.filtering import filter_cycles

    vehicles = {"series_hybrid": socp.Vehicle()}
    for k in ("battery_electric_bus", "fuel_cell_bus", "plug_in_bus"):
        vehicles[k] = socp.load_vehicle(EXAMPLES + k + ".toml")
    for vn, veh in vehicles.items():
        t = time.perf_counter()
        report(f"builtin line 10 m {vn}", socp.solve(socp.builtin_route(), veh, ds=10.0))
        if quick:
            continue
        for cyc in ("braunschweig", "bus_nuremberg_r36", "manhattan"):
            fr = filter_cycles([resolve_cycle(cyc)], veh, ds=10.0)
            report(f"{cyc} 10 m {vn}", fr.result)
    from socp.apps.day import solve_day
    from socp.model.day import load_day
    day = load_day("examples/day.toml")
    dr = solve_day(day)
    report("examples/day.toml", dr.result)


if __name__ == "__main__":
    main("--quick" in sys.argv)
