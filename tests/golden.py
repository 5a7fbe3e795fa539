"""Pinned figures of the three reference runs: a change to any of them must be a
deliberate one, stated in the commit that updates this table.

History: measured at socp 0.1.0 (commit 9263a80) and unchanged by the rebuild of the
house; the built-in line and the DP line changed when the EM limits started to allow for
the road force's change along a segment (node grade instead of midpoint grade): built-in
line 143.6917755 -> 143.6908419 MJ, DP line (SCP) 12.9085116 -> 12.9082767 MJ in 6 SCP
iterations instead of 5, DP 12.9702368 -> 12.9698210 MJ; Braunschweig (flat) unchanged.
Braking energy when the re-drive's slack battery-loss cones were tightened (core/tight_split.py:
the phantom loss booked as friction, fuel and battery trajectory bit-identical): built-in line
0.4730387 -> 0.5110478 kWh, Braunschweig 0.7022683 -> 0.7637495 kWh.
"""

from conftest import TOL

BUILTIN_LINE_10M = {  # socp run
    "fuel_mj": 143.69084191513454, "iterations": 5, "braking_energy_kwh": 0.511047817201296,
    "max_speed_kmh": 56.55817427057875, "driving_time_s": 2295.8961067117098,
}
BRAUNSCHWEIG_10M = {  # socp filter braunschweig
    "fuel_mj": 100.8861936068791, "iterations": 4, "braking_energy_kwh": 0.7637495172472705,
    "max_speed_kmh": 54.8013545771574, "driving_time_s": 1322.6286763922421,
    "original_unfollowable_samples": 86, "filtered_unfollowable_samples": 0,
}
DP_LINE_10M = {  # socp validate-dp (SCP, and the DP at 81 x 81)
    "scp_fuel_mj": 12.90827672537494, "scp_iterations": 6, "dp_fuel_mj": 12.969820954734384,
    # pinned 2026-12-17 (ed7e181, `socp validate-dp --json`), for the README's block
    "dp_own_split_fuel_mj": 13.027903633831668, "dp_stretched_fuel_mj": 12.945318013538532,
}

GTFS_CAIRNS_10M = {  # socp gtfs tests/data/gtfs_cairns --trip CNS2014-CNS_MUL-Weekday-00-4173208, then socp run
    # pinned 2026-12-17 (issue 31, part 3); its braking energy is ~0 (no budget presses it), so not pinned
    "fuel_mj": 163.41640309174997, "iterations": 4, "max_speed_kmh": 48.78791018776764,
    "driving_time_s": 2578.9999991455725,
}


def check(summary: dict, golden: dict) -> list[str]:
    """The figures of ``summary`` that differ from ``golden`` (empty when all agree)."""
    bad = []
    for key, want in golden.items():
        got = summary[key]
        if isinstance(want, int):
            ok = got == want
        else:
            rtol = TOL["golden_fuel"] if "fuel" in key else TOL["golden_figure"]
            ok = abs(got - want) <= rtol * abs(want)
        if not ok:
            bad.append(f"{key}: {got!r}, pinned {want!r}")
    return bad
