"""Held-out lines of 20-30 intervals and 17-23 km (issue 28 at ds = 2 m: 8 900-11 500 nodes,
like the hidden 27-interval line of 11 226 nodes), made from the bundled cycles, one after
the other (each next cycle starts where the last one stopped), written as route files.

    python bench/lines_2m.py /tmp/lines     # writes ftp75.toml, nedc_udds.toml, wvu_udds.toml
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

LINES = {"ftp75": ("ftp75",), "nedc_udds": ("nedc", "udds"), "wvu_udds": ("wvu_city", "udds")}


def line_route(cycles):
    from socp.model import cycles_to_route, resolve_cycle
    from socp.model.cycle import cycle_from_arrays

    t, v = [], []
    for name in cycles:
        c = resolve_cycle(name)
        t0 = t[-1][-1] + 1.0 if t else 0.0
        t.append(np.asarray(c.time_s, float) - c.time_s[0] + t0)
        v.append(np.asarray(c.speed_mps, float) * 3.6)
    route = cycles_to_route([cycle_from_arrays(np.concatenate(t), np.concatenate(v), "+".join(cycles))]).route
    return dataclasses.replace(route, timetable=False)  # a line's route file, as the built-in line


def main(argv=None) -> int:
    from socp.model.route_file import route_toml

    out = Path((argv or sys.argv[1:] or ["."])[0])
    out.mkdir(parents=True, exist_ok=True)
    for name, cycles in LINES.items():
        route = line_route(cycles)
        (out / f"{name}.toml").write_text(route_toml(route, header=[f"held-out line: {' + '.join(cycles)}"]))
        print(name, route.stop_positions_m.size - 1, "intervals", f"{route.stop_positions_m[-1]:.0f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
