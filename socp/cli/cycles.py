"""``socp cycles``: the bundled driving cycles, one line each."""

from __future__ import annotations


def add_parser(subparsers):
    p = subparsers.add_parser("cycles", help="list the bundled driving cycles")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..model import bundled_cycles, cycles_to_route, read_cycle

    print(f"{'name':<22}{'duration s':>11}{'distance km':>13}{'stops':>7}{'max km/h':>10}")
    for name, path in bundled_cycles().items():
        c = read_cycle(path)
        stops = cycles_to_route([c]).route.stop_positions_m.size  # the route socp filter makes of it
        print(f"{name:<22}{c.duration_s:>11.0f}{c.distance_m[-1] / 1e3:>13.3f}{stops:>7}{c.speed_mps.max() * 3.6:>10.1f}")
    print("\nStops as socp filter counts them: the start and the end included (intervals = stops - 1).")
    print("Provenance and licences: model/cycles/PROVENANCE.md in the installed package.")
    return 0
