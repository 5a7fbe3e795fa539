"""Lines with many traffic signals, for the signal benchmark and tests (issue 26): a signal
every ``spacing_m``, a stop after every ``stop_every`` signals, random timings."""

from __future__ import annotations

import numpy as np

from socp.model import route_from_mapping


def signal_line_mapping(n_signals: int, spacing_m: float = 150.0, seed: int = 26, stop_every: int = 6,
                        speed_kmh: float = 50.0, pace_kmh: float = 20.0, green_at_pace: bool = False) -> dict:
    """The route-file mapping of the line: cycles of 80-120 s, green 30-60 % of each,
    budgets at ``pace_kmh``; with ``green_at_pace``, each signal is green when a bus at that
    pace passes it (as a recorded trip's signals are for the bus that recorded it)."""
    rng = np.random.default_rng(seed)
    stops, signals, pos = [{"position_m": 0.0}], [], 0.0
    clock = 0.0  # when the bus at pace leaves the last stop
    for i in range(n_signals):
        pos += spacing_m
        cycle = rng.uniform(80.0, 120.0)
        green = rng.uniform(0.3, 0.6) * cycle
        first = float(rng.uniform(0.0, cycle))
        if green_at_pace:
            at = clock + (pos - stops[-1]["position_m"]) / (pace_kmh / 3.6)
            first = float((at - green / 2) % cycle)
        signals.append({"position_m": pos, "t_first_green_s": first, "green_s": green, "red_s": cycle - green})
        if (i + 1) % stop_every == 0 or i == n_signals - 1:
            stop = pos + spacing_m / 2
            budget = (stop - stops[-1]["position_m"]) / (pace_kmh / 3.6)
            stops.append({"position_m": stop, "max_time_s": budget, "dwell_s": 15.0})
            clock += budget + 15.0
            pos = stop - spacing_m / 2
    return {"name": f"{n_signals} signals", "stops": stops, "speed_limit": {"position_m": [0.0], "kmh": [speed_kmh]},
            "signals": signals}


def signal_line(n_signals: int, **kwargs):
    return route_from_mapping(signal_line_mapping(n_signals, **kwargs))


def signal_line_toml(mapping: dict) -> str:
    """The mapping as a route file (socp run reads it)."""
    lines = [f'name = "{mapping["name"]}"', "[speed_limit]",
             f"position_m = {mapping['speed_limit']['position_m']}", f"kmh = {mapping['speed_limit']['kmh']}"]
    for table, rows in (("stops", mapping["stops"]), ("signals", mapping["signals"])):
        for row in rows:
            lines.append(f"[[{table}]]")
            lines.extend(f"{k} = {float(v)!r}" for k, v in row.items())
    return "\n".join(lines) + "\n"


__all__ = ["signal_line", "signal_line_mapping", "signal_line_toml"]
