"""Held-out lines of 20-30 intervals and 17-23 km (issue 28 at ds = 2 m: 8 700-11 500 nodes,
like the hidden 27-interval line of 11 226 nodes), written as route files: lines drawn as the
built-in one was (``synthetic_line``: 28 stops, staircase limits, grade, 1.25x budgets; other
seeds), and bundled cycles one after the other (each next cycle starts where the last one
stopped; their routes' speed limits step every 25 m, the envelope of the recorded speed).

    python bench/lines_2m.py /tmp/lines     # line7.toml, line11.toml, ftp75.toml, nedc_udds.toml, wvu_udds.toml
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

LINES = {"ftp75": ("ftp75",), "nedc_udds": ("nedc", "udds"), "wvu_udds": ("wvu_city", "udds")}
SEEDS = (7, 11)


def synthetic_line(seed: int):
    """A line drawn as model/lines/example_line.toml says it was: 28 stops 400-1200 m apart,
    a staircase of 30-70 km/h limits (24 steps), grade within +-3 % (mean-reverting, every
    500 m), dwell 8-25 s, budgets 1.25x the default bus's minimum time at ds = 10 m rounded up."""
    from socp.core.minimum_time import minimum_time_profile
    from socp.model import Route, Vehicle, make_grid

    rng = np.random.default_rng(seed)
    stops = np.round(np.concatenate([[0.0], np.cumsum(rng.uniform(400, 1200, 27))]), -1)
    lim_pos = np.concatenate([[0.0], np.sort(np.round(rng.uniform(0, stops[-1], 24), -1))])
    grade_pos = np.arange(0.0, stops[-1] + 1.0, 500.0)
    grade = np.zeros(grade_pos.size)
    for k in range(1, grade.size):
        grade[k] = np.clip(0.7 * grade[k - 1] + rng.normal(0, 1.2), -3, 3)
    route = Route(stop_positions_m=stops, budget_s=np.full(27, 1e4), dwell_s=np.round(rng.uniform(8, 25, 28)),
                  speed_limit_positions_m=np.unique(lim_pos),
                  speed_limit_mps=rng.choice([30.0, 40.0, 50.0, 60.0, 70.0], np.unique(lim_pos).size) / 3.6,
                  grade_positions_m=grade_pos, grade_percent=np.round(grade, 1), name=f"synthetic line {seed}")
    _, t_min = minimum_time_profile(make_grid(route, 10.0), Vehicle())
    return route.with_budgets(np.ceil(1.25 * t_min))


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
    made = [(f"line{seed}", synthetic_line(seed), f"drawn as the built-in line, seed {seed}") for seed in SEEDS]
    made += [(name, line_route(cycles), " + ".join(cycles)) for name, cycles in LINES.items()]
    for name, route, what in made:
        (out / f"{name}.toml").write_text(route_toml(route, header=[f"held-out line: {what}"]))
        print(name, route.stop_positions_m.size - 1, "intervals", f"{route.stop_positions_m[-1]:.0f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
