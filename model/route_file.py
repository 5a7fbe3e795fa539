"""Writing a route file: the TOML of the README's *Files* section, which ``load_route`` reads
back to the same route (``route_from_mapping`` is the schema; this is its inverse for the
keys a route made by a program has: stops with their dwell, budget, arrive-by, load and
name, speed limits, minimum speeds, grade)."""

from __future__ import annotations

import json
import math

import numpy as np

from .errors import InputError
from .route import Route
from .units import KMH


def _number(x: float) -> str:
    """A float as TOML reads it back exactly (``inf``/``nan`` are TOML too)."""
    x = float(x)
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if math.isnan(x):
        return "nan"
    return repr(x)


def _string(text: str) -> str:
    return json.dumps(str(text), ensure_ascii=False)  # JSON's escapes are TOML's basic-string escapes


def _comment(text: str) -> str:
    return "# " + " ".join(str(text).splitlines())


def _table(name: str, positions, values, key: str, scale: float = 1.0) -> list[str]:
    pos = ", ".join(_number(p) for p in positions)
    val = ", ".join(_number(round(v / scale, 9)) for v in values)
    return ["", f"[{name}]", f"position_m = [{pos}]", f"{key} = [{val}]"]


def route_toml(route: Route, header=(), stop_names=None, stop_comments=None) -> str:
    """The route file of ``route``: ``header`` lines as comments at the top, each stop's
    ``stop_names`` as its ``name`` and ``stop_comments`` as a comment above it. Raises
    ValueError for what the file cannot hold (signals, a signal plan, a timetable)."""
    if route.signals is not None or route.signal_plan is not None or route.timetable:
        raise InputError("route_toml writes routes without signals or a kept timetable")
    lines = [_comment(h) for h in header]
    lines.append(f"name = {_string(route.name)}")
    n = route.stop_positions_m.size
    for k in range(n):
        lines.append("")
        if stop_comments is not None:
            lines.append(_comment(stop_comments[k]))
        lines.append("[[stops]]")
        if stop_names is not None and stop_names[k]:
            lines.append(f"name = {_string(stop_names[k])}")
        lines.append(f"position_m = {_number(route.stop_positions_m[k])}")
        if route.dwell_s[k]:
            lines.append(f"dwell_s = {_number(route.dwell_s[k])}")
        if k > 0 and np.isfinite(route.budget_s[k - 1]):
            lines.append(f"max_time_s = {_number(route.budget_s[k - 1])}")
        if route.arrive_by_s is not None and np.isfinite(route.arrive_by_s[k]):
            lines.append(f"arrive_by_s = {_number(route.arrive_by_s[k])}")
        if k < n - 1 and route.payload_kg[k]:
            lines.append(f"load_kg = {_number(route.payload_kg[k])}")
    lines += _table("speed_limit", route.speed_limit_positions_m, route.speed_limit_mps, "kmh", KMH)
    if route.speed_min_mps is not None:
        lines += _table("speed_min", route.speed_min_positions_m, route.speed_min_mps, "kmh", KMH)
    if route.grade_positions_m is not None:
        lines += _table("grade", route.grade_positions_m, route.grade_percent, "percent")
    return "\n".join(lines) + "\n"


__all__ = ["route_toml"]
