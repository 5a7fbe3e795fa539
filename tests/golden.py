"""Pinned figures of the three reference runs, measured before the house was rebuilt
(socp 0.1.0, commit 9263a80) and unchanged since: a change to any of them must be a
deliberate one, stated in the commit that updates this table.

Fuel is pinned to ``FUEL_RTOL`` (far below any physical change, above round-off between
machines); iterations exactly; the other figures to ``FIGURE_RTOL``."""

FUEL_RTOL = 1e-8
FIGURE_RTOL = 1e-7

BUILTIN_LINE_10M = {  # socp run
    "fuel_mj": 143.6917754772669, "iterations": 5, "braking_energy_kwh": 0.4730281871442823,
    "max_speed_kmh": 56.55692891066814, "driving_time_s": 2295.909816302168,
}
BRAUNSCHWEIG_10M = {  # socp filter braunschweig
    "fuel_mj": 100.8861936068791, "iterations": 4, "braking_energy_kwh": 0.7022682745408833,
    "max_speed_kmh": 54.8013545771574, "driving_time_s": 1322.6286763922421,
    "original_unfollowable_samples": 86, "filtered_unfollowable_samples": 0,
}
DP_LINE_10M = {  # socp validate-dp (SCP, and the DP at 81 x 81)
    "scp_fuel_mj": 12.90851157942377, "scp_iterations": 5, "dp_fuel_mj": 12.97023679997362,
}


def check(summary: dict, golden: dict) -> list[str]:
    """The figures of ``summary`` that differ from ``golden`` (empty when all agree)."""
    bad = []
    for key, want in golden.items():
        got = summary[key]
        if isinstance(want, int):
            ok = got == want
        else:
            rtol = FUEL_RTOL if "fuel" in key else FIGURE_RTOL
            ok = abs(got - want) <= rtol * abs(want)
        if not ok:
            bad.append(f"{key}: {got!r}, pinned {want!r}")
    return bad
