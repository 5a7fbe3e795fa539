"""``socp cycles``: the bundled driving cycles, one line each."""

from __future__ import annotations


def add_parser(subparsers):
    p = subparsers.add_parser("cycles", help="list the bundled driving cycles")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..model import CycleOptions, bundled_cycles, read_cycle
    from ..model.cycle import detect_stops

    print(f"{'name':<22}{'duration s':>11}{'distance km':>13}{'stops':>7}{'max km/h':>10}")
    for name, path in bundled_cycles().items():
        c = read_cycle(path)
        stops = detect_stops(c, CycleOptions()).position_m.size - 2
        print(f"{name:<22}{c.duration_s:>11.0f}{c.distance_m[-1] / 1e3:>13.3f}{stops:>7}{c.speed_mps.max() * 3.6:>10.1f}")
    print("\nProvenance and licences: model/cycles/PROVENANCE.md in the installed package.")
    return 0
