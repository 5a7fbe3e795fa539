"""Energy per km, auxiliary share and solve time of every example powertrain (issue 17).

    python bench/bench_powertrains.py [--repeat 3] [--out bench/results/powertrains.json]

On the built-in line (``socp.solve``, ds = 10 m) and Braunschweig (``filter_cycles``,
ds = 10 m) with each vehicle of ``examples/vehicles``; solve times are the median of
``--repeat`` runs, interleaved, with the numba kernels warmed up first, and every ratio is
to the hybrid of the same run. Every result must be optimal and verified.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import socp
from socp.apps.filtering import filter_cycles
from socp.model import resolve_cycle

ROOT = Path(__file__).resolve().parents[1]
VEHICLES = ["series_hybrid_bus", "battery_electric_bus", "fuel_cell_bus", "plug_in_bus"]


def _run(route_name: str, vehicle):
    if route_name == "built-in":
        return socp.solve(socp.builtin_route(), vehicle, ds=10.0)
    return filter_cycles([resolve_cycle("braunschweig")], vehicle, ds=10.0).result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "bench" / "results" / "powertrains.json"))
    args = ap.parse_args()
    vehicles = {name: socp.load_vehicle(ROOT / "examples" / "vehicles" / f"{name}.toml") for name in VEHICLES}
    _run("built-in", vehicles["series_hybrid_bus"])  # warm up the kernels
    times: dict[tuple, list] = {}
    rows = {}
    for _ in range(args.repeat):
        for route in ("built-in", "braunschweig"):
            for name, veh in vehicles.items():
                start = time.perf_counter()
                result = _run(route, veh)
                times.setdefault((route, name), []).append(time.perf_counter() - start)
                assert result.ok, (route, name, result.status)
                rows[(route, name)] = result.summary(reference=False)
    out = []
    for (route, name), s in rows.items():
        t = statistics.median(times[(route, name)])
        t_hybrid = statistics.median(times[(route, "series_hybrid_bus")])
        energy_kwh = s["energy_kwh_per_km"] * s["distance_m"] / 1e3
        out.append({
            "route": route, "vehicle": name, "powertrain": vehicles[name].powertrain,
            "energy_kwh_per_km": s["energy_kwh_per_km"], "auxiliary_energy_kwh": s["auxiliary_energy_kwh"],
            "auxiliary_share": s["auxiliary_energy_kwh"] / energy_kwh if energy_kwh else 0.0,
            "battery_energy_used_kwh": s["battery_energy_used_kwh"], "fuel_l_per_100km": s.get("fuel_l_per_100km"),
            "hydrogen_kg_per_100km": s.get("hydrogen_kg_per_100km"), "cost_eur": s.get("cost_eur"),
            "iterations": s["iterations"], "solve_time_s": t, "time_vs_hybrid": t / t_hybrid,
        })
        print(f"{route:<13}{name:<22}{s['energy_kwh_per_km']:>8.3f} kWh/km  aux {out[-1]['auxiliary_share']:>5.1%}"
              f"  {s['iterations']} its  {t:6.2f} s  x{t / t_hybrid:.2f} of the hybrid")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps({"machine": platform.platform(), "python": platform.python_version(),
                                          "socp": socp.__version__, "date": time.strftime("%Y-%m-%d %H:%M"),
                                          "repeat": args.repeat, "cases": out}, indent=2) + "\n")


if __name__ == "__main__":
    main()
