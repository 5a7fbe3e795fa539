"""Time-domain driving cycles: reading, validation, and conversion to a route.

A cycle is ``time_s,speed_kmh`` (any constant or varying time step). Converting one or
several recorded runs of a line to a distance-domain :class:`Route`:

- distance: trapezoidal integral of speed;
- stops: wherever the speed stays below ``standstill_kmh`` (default 1 km/h, so a measured
  trace with GPS noise at rest is handled) for at least ``min_standstill_s`` (default 2 s);
  standstills closer than ``min_interval_m`` (default 10 m, queue creeping) merge into one
  stop; the start and the end of the cycle are always stops. With given stop positions
  (``stop_position_m,dwell_s`` CSV) only those are stops: standstills elsewhere (signals,
  queues) are not, and a stop's standstill must lie within ``stop_tolerance_m`` (50 m);
- speed limit v_max(s): the cycle's speed over distance, maximum over windows of
  ``envelope_m`` (default 25 m) widened by one window on each side, plus
  ``speed_margin_kmh`` (default 5 km/h), optionally capped by ``speed_cap_kmh``;
- time budget of each interval: its duration in the cycle (departure to arrival) times
  ``1 + time_margin`` (default 0.02, a test-cycle style tolerance: Braunschweig has two
  105 m intervals in 16 s that need 2.4 m/s^2 where the default bus gives 1.2, 1 % short;
  0 keeps the cycle's own times exactly); dwell times: the standstill durations.
- with traffic signals (``signal_position_m,t_first_green_s,green_s,red_s`` CSV), whose
  timings run on the trip's clock, the timetable is the runs' own: budgets without the
  time margin and the recorded dwell at each stop, so the bus leaves every stop when the
  runs did (on average).
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .toml_keys import did_you_mean
from .errors import InputError
from .resources import bundled_cycles
from .route import Route, interval_name
from .signals import FIELDS as SIGNAL_FIELDS, Signals
from .units import KMH



@dataclass(frozen=True, eq=False)
class Cycle:
    time_s: np.ndarray
    speed_mps: np.ndarray
    name: str = "cycle"
    # the road under the bus per sample, if recorded: its grade, or the altitude it is
    # derived from over distance (``grade_over_distance``)
    grade_percent: np.ndarray | None = None
    altitude_m: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = np.asarray(self.time_s, dtype=float)
        v = np.asarray(self.speed_mps, dtype=float)
        w = f"cycle '{self.name}'"
        if t.ndim != 1 or t.shape != v.shape:
            raise InputError(f"{w}: time and speed must be one-dimensional and of equal length")
        if t.size < 2:
            raise InputError(f"{w}: needs at least two samples, got {t.size}")
        for arr, what in ((t, "time"), (v, "speed")):
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise InputError(f"{w}: sample {bad[0]} has {what} {arr[bad[0]]!r}; expected a finite number")
        bad = np.flatnonzero(v < 0)
        if bad.size:
            raise InputError(f"{w}: sample {bad[0]} has negative speed {v[bad[0]] / KMH:g} km/h")
        step = np.diff(t)
        bad = np.flatnonzero(step <= 0)
        if bad.size:
            i = bad[0] + 1
            what = "repeats" if step[bad[0]] == 0 else "goes back to"
            raise InputError(f"{w}: time {what} {t[i]:g} s at sample {i} (after {t[i - 1]:g} s); time must increase")
        if not np.any(v > 0):
            raise InputError(f"{w}: the vehicle never moves")
        object.__setattr__(self, "time_s", t)
        object.__setattr__(self, "speed_mps", v)
        for name, bound in (("grade_percent", 40.0), ("altitude_m", 1e4)):
            values = getattr(self, name)
            if values is None:
                continue
            arr = np.asarray(values, dtype=float)
            if arr.shape != t.shape:
                raise InputError(f"{w}: {name} needs one value per sample ({t.size}), got {arr.size}")
            bad = np.flatnonzero(~np.isfinite(arr) | (np.abs(arr) > bound))
            if bad.size:
                raise InputError(f"{w}: sample {bad[0]} has {name} {float(arr[bad[0]]):g}; expected a finite "
                                 f"number within +-{bound:g}")
            object.__setattr__(self, name, arr)

    def grade_over_distance(self, window_m: float) -> np.ndarray | None:
        """Grade (percent) at every sample, from the recorded grade or from the altitude:
        the altitude over distance smoothed by a moving average over ``window_m`` (GPS
        altitude is noisy), then differentiated. None if the cycle carries neither."""
        if self.grade_percent is not None:
            return self.grade_percent
        if self.altitude_m is None:
            return None
        s = self.distance_m
        moving = np.concatenate([[True], np.diff(s) > 1e-9])  # one altitude per position
        s_u, h_u = s[moving], self.altitude_m[moving]
        if s_u.size < 2:
            return np.zeros_like(s)
        fine = np.arange(0.0, s_u[-1] + 1.0, 1.0)  # a 1 m grid, so the window is in metres
        h = np.interp(fine, s_u, h_u)
        half = max(int(round(window_m / 2)), 1)
        kernel = np.ones(2 * half + 1) / (2 * half + 1)
        padded = np.concatenate([np.full(half, h[0]), h, np.full(half, h[-1])])
        smooth = np.convolve(padded, kernel, mode="valid")
        grade = 100.0 * np.gradient(smooth, fine) if fine.size > 1 else np.zeros(1)
        return np.interp(s, fine, grade)

    @property
    def distance_m(self) -> np.ndarray:
        """Distance at every sample: trapezoidal integral of speed."""
        return np.concatenate([[0.0], np.cumsum(0.5 * (self.speed_mps[1:] + self.speed_mps[:-1]) * np.diff(self.time_s))])

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])


def cycle_from_arrays(time_s, speed_kmh, name: str = "cycle") -> Cycle:
    return Cycle(np.asarray(time_s, dtype=float), np.asarray(speed_kmh, dtype=float) * KMH, name=name)


# Column headings as spreadsheets and loggers write them: a quantity and its unit, as
# ``time_s``, ``time [s]``, ``Time (s)``, ``speed [km/h]``, ``vehicle speed (m/s)``.
_QUANTITIES = {"time": "time", "t": "time", "speed": "speed", "v": "speed", "velocity": "speed",
               "grade": "grade", "slope": "grade", "gradient": "grade", "altitude": "altitude",
               "elevation": "altitude", "height": "altitude",
               "position": "position", "stop position": "position", "distance": "position", "dwell": "dwell",
               "dwell time": "dwell", "signal position": "position", "t first green": "first green",
               "first green": "first green", "green": "green", "red": "red"}
_UNITS = {  # quantity -> unit -> factor to the unit socp reads (s, km/h, m)
    "time": {"s": 1.0, "sec": 1.0},
    "speed": {"kmh": 1.0, "km/h": 1.0, "kph": 1.0, "m/s": 3.6, "mps": 3.6, "mph": 1.609344},
    "position": {"m": 1.0, "km": 1000.0},
    "dwell": {"s": 1.0, "sec": 1.0},
    "grade": {"percent": 1.0, "%": 1.0, "pct": 1.0},
    "altitude": {"m": 1.0},
    "first green": {"s": 1.0, "sec": 1.0},
    "green": {"s": 1.0, "sec": 1.0},
    "red": {"s": 1.0, "sec": 1.0},
}
_HEADING = re.compile(r"(?P<name>.+?)\s*[\[(]\s*(?P<unit>[^\])]*?)\s*[\])]")  # name [unit], name (unit)


def _heading(cell: str) -> tuple[str | None, str | None]:
    """(quantity, unit) of a column heading; None where not recognised."""
    text = cell.strip().lower()
    match = _HEADING.fullmatch(text)
    if match:
        name, unit = match["name"], match["unit"].replace(" ", "")
    elif "_" in text:
        name, unit = text.rsplit("_", 1)
    else:
        name, unit = text, None
    name = " ".join(name.replace("_", " ").split())
    quantity = _QUANTITIES.get(name) or _QUANTITIES.get(name.split(" ")[-1] if name else "")
    return quantity, unit


def _read_text(path: Path, what: str) -> str:
    """The file's text: UTF-8 with or without a byte-order mark, or UTF-16 with one."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{path}: {what} file not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, not a {what} file") from None
    encoding = "utf-16" if raw[:2] in (b"\xff\xfe", b"\xfe\xff") else "utf-8-sig"
    try:
        return raw.decode(encoding)
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not a text CSV file (byte 0x{raw[exc.start]:02x} at offset {exc.start} "
                         f"is not {encoding.removesuffix('-sig').upper()})") from None


def _read_table(path: Path, what: str) -> tuple[list[str], list[tuple[int, list[str]]], str, int]:
    """Header cells, data rows (with their line numbers), the separator and the header's
    line number of a CSV as
    spreadsheets save it: ``,``, ``;`` (with decimal commas) or tabs, CRLF line ends, an
    optional Excel ``sep=;`` first line."""
    lines = _read_text(path, what).splitlines()
    first, sep = 0, None
    if lines and lines[0].strip().lower().startswith("sep=") and len(lines[0].strip()) == 5:
        first, sep = 1, lines[0].strip()[4]
    while first < len(lines) and not lines[first].strip():
        first += 1
    if first >= len(lines):
        return [], [], ",", 1
    if sep is None:  # the header tells: a ';' or a tab there is the separator
        sep = next((c for c in (";", "\t") if c in lines[first]), ",")
    rows = list(csv.reader(lines[first:], delimiter=sep))
    data = [(first + i + 1, r) for i, r in enumerate(rows) if i and r and any(c.strip() for c in r)]
    return rows[0], data, sep, first + 1


def _number(cell: str) -> float:
    """A number as written, a decimal comma included (``5,5``); ValueError otherwise."""
    text = cell.strip()
    if "," in text and "." not in text:
        text = text.replace(",", ".")
    return float(text)


def _check_width(path: Path, line: int, row: list[str], header: list[str], sep: str) -> None:
    """More values than headings: a decimal comma in a comma-separated file, most likely."""
    width = len(row)
    while width and not row[width - 1].strip():
        width -= 1
    if width > len(header):
        hint = "; decimal commas need ';' as the separator" if sep == "," else ""
        raise InputError(f"{path}: line {line}: {width} values '{sep.join(row)}' under {len(header)} headings{hint}")


def _columns(path: Path, header: list[str], sep: str, line: int, wanted: dict[str, bool], expected: str) -> dict:
    """For each wanted quantity (value: required), (column index, factor, heading)."""
    found: dict[str, tuple[int, float, str]] = {}
    unknown_unit = None
    for i, cell in enumerate(header):
        quantity, unit = _heading(cell)
        if quantity not in wanted:
            continue
        factor = _UNITS[quantity].get(unit or "")
        if factor is None:
            unknown_unit = unknown_unit or (cell, quantity, unit)
            continue
        if quantity in found:  # which one the user meant is theirs to say, not the first one's to win
            first, _, heading = found[quantity]
            raise InputError(f"{path}: line {line}: two columns give the {quantity}: '{heading}' (column {first + 1}) "
                             f"and '{cell.strip()}' (column {i + 1}); keep one")
        found[quantity] = (i, factor, cell.strip())
    missing = [q for q, required in wanted.items() if required and q not in found]
    if missing:
        shown = ", ".join(repr(h) for h in header)
        why = ""
        if unknown_unit and unknown_unit[1] in missing:
            cell, quantity, unit = unknown_unit
            why = (f"; '{cell.strip()}' has {'no unit' if not unit else f'the unit {unit!r}'}, known for {quantity}: "
                   f"{', '.join(_UNITS[quantity])}")
        raise InputError(f"{path}: line {line}: header must be '{expected}' (units may also be written "
                         f"'time [s]', 'speed (km/h)', ...); found {shown} (separator {sep!r}){why}")
    return found


def read_cycle(path: str | Path) -> Cycle:
    """Read a ``time_s,speed_kmh`` CSV; errors name the file and the line.

    Spreadsheet files are read too: a byte-order mark, CRLF line ends, ``;`` or tab
    separators with decimal commas, headings with their unit in brackets (``time [s]``,
    ``Speed (km/h)``, speed also in m/s or mph); other columns are ignored."""
    path = Path(path)
    header, data, sep, header_line = _read_table(path, "cycle")
    if not header:
        raise InputError(f"{path}: empty file; expected a header 'time_s,speed_kmh' and samples")
    cols = _columns(path, header, sep, header_line, {"time": True, "speed": True, "grade": False, "altitude": False},
                    "time_s,speed_kmh")
    if not data:
        raise InputError(f"{path}: header only, no samples")
    t = np.empty(len(data))
    v = np.empty(len(data))
    road = {q: np.empty(len(data)) for q in ("grade", "altitude") if q in cols}
    (ti, tf, t_name), (vi, vf, v_name) = cols["time"], cols["speed"]
    for j, (line, r) in enumerate(data):
        _check_width(path, line, r, header, sep)
        if len(r) <= max(ti, vi, *(cols[q][0] for q in road)):
            raise InputError(f"{path}: line {line}: expected values for '{t_name}' and '{v_name}'"
                             f"{''.join(f' and {cols[q][2]!r}' for q in road)}, got '{sep.join(r)}'")
        cells = [(t, r[ti], t_name, tf), (v, r[vi], v_name, vf)]
        cells += [(road[q], r[cols[q][0]], cols[q][2], cols[q][1]) for q in road]
        for arr, cell, what, factor in cells:
            try:
                arr[j] = _number(cell) * factor
            except ValueError:
                raise InputError(f"{path}: line {line}: {what} '{cell.strip()}' is not a number") from None
            if not np.isfinite(arr[j]):
                raise InputError(f"{path}: line {line}: {what} is {cell.strip()}; expected a finite number")
        if v[j] < 0:
            raise InputError(f"{path}: line {line}: negative speed {v[j]:g} km/h")
        if "grade" in road and abs(road["grade"][j]) > 40:
            raise InputError(f"{path}: line {line}: {cols['grade'][2]} {road['grade'][j]:g} %; a road grade is "
                             f"within +-40 %")
        if j and t[j] <= t[j - 1]:
            what = "repeats" if t[j] == t[j - 1] else "goes back to"
            raise InputError(f"{path}: line {line}: time {what} {t[j]:g} s (previous {t[j - 1]:g} s); time must increase")
    name = path.stem
    try:
        return Cycle(t, v * KMH, name=name, grade_percent=road.get("grade"), altitude_m=road.get("altitude"))
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None


def resolve_cycle(name_or_path: str | Path) -> Cycle:
    """A bundled cycle by name, or a CSV file by path."""
    bundled = bundled_cycles()
    if str(name_or_path) in bundled:
        return read_cycle(bundled[str(name_or_path)])
    path = Path(name_or_path)
    if not path.exists() and path.suffix == "":
        hint = did_you_mean(str(name_or_path), bundled, "bundled cycles")
        raise InputError(f"'{name_or_path}' is neither a cycle file nor a bundled cycle{hint}")
    return read_cycle(path)


def read_stops(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a ``stop_position_m,dwell_s`` CSV (as in the measured TUM route data); dwell
    optional. Spreadsheet files as :func:`read_cycle` reads them."""
    path = Path(path)
    header, data, sep, header_line = _read_table(path, "stops")
    if not header:
        raise InputError(f"{path}: empty file; expected a header 'stop_position_m,dwell_s' and stops")
    cols = _columns(path, header, sep, header_line, {"position": True, "dwell": False}, "stop_position_m,dwell_s")
    pi, pf, _ = cols["position"]
    di, df, _ = cols.get("dwell", (None, 1.0, ""))
    pos, dwell = [], []
    for line, r in data:
        _check_width(path, line, r, header, sep)
        try:
            pos.append(_number(r[pi]) * pf if pi < len(r) else float("nan"))
            has_dwell = di is not None and di < len(r) and r[di].strip()
            dwell.append(_number(r[di]) * df if has_dwell else 0.0)
        except ValueError:
            raise InputError(f"{path}: line {line}: '{sep.join(r)}' is not 'position,dwell' numbers") from None
        if not np.isfinite(pos[-1]) or not np.isfinite(dwell[-1]) or dwell[-1] < 0:
            raise InputError(f"{path}: line {line}: position and dwell must be finite, dwell >= 0")
    if len(pos) < 2:
        raise InputError(f"{path}: needs at least two stops")
    pos_a = np.array(pos)
    bad = np.flatnonzero(np.diff(pos_a) <= 0)
    if bad.size:
        line = data[bad[0] + 1][0]
        raise InputError(f"{path}: line {line}: stop positions must increase ({pos_a[bad[0] + 1]:g} after {pos_a[bad[0]]:g})")
    return pos_a, np.array(dwell)


def read_signals(path: str | Path) -> Signals:
    """Read a ``signal_position_m,t_first_green_s,green_s,red_s`` CSV (as measured bus
    data comes with it; model/signals.py says what the fields mean). Spreadsheet files as
    :func:`read_cycle` reads them; an error names the line."""
    path = Path(path)
    expected = ",".join(SIGNAL_FIELDS)
    header, data, sep, header_line = _read_table(path, "signals")
    if not header:
        raise InputError(f"{path}: empty file; expected a header '{expected}' and signals")
    wanted = {"position": True, "first green": True, "green": True, "red": True}
    cols = _columns(path, header, sep, header_line, wanted, expected)
    values, rows = [], []
    for line, r in data:
        _check_width(path, line, r, header, sep)
        row = []
        for q in wanted:
            i, factor, heading = cols[q]
            cell = r[i].strip() if i < len(r) else ""
            if not cell:  # a short row or an empty cell: the field by its heading, not a nan in a list
                raise InputError(f"{path}: line {line}: {heading} is missing (expected {expected}), got '{sep.join(r)}'")
            try:
                row.append(_number(cell) * factor)
            except ValueError:
                raise InputError(f"{path}: line {line}: '{sep.join(r)}' is not four numbers ({expected}): "
                                 f"{heading} is '{cell}'") from None
        values.append(row)
        rows.append(f"line {line}")
    if not values:
        raise InputError(f"{path}: no signals under the header")
    v = np.array(values)
    return Signals(v[:, 0], v[:, 1], v[:, 2], v[:, 3], source=str(path), rows=tuple(rows))


@dataclass(frozen=True)
class CycleOptions:
    """How a cycle becomes a route (see the module docstring)."""

    standstill_kmh: float = 1.0
    min_standstill_s: float = 2.0
    min_interval_m: float = 10.0
    stop_tolerance_m: float = 50.0
    envelope_m: float = 25.0
    speed_margin_kmh: float = 5.0
    speed_cap_kmh: float | None = None
    time_margin: float = 0.02
    budget_quantile: float | None = None  # several runs: None = mean duration
    length_tolerance: float = 0.05  # several runs: relative length disagreement allowed
    grade_window_m: float = 50.0  # altitude smoothed over this distance before it becomes a grade

    def __post_init__(self) -> None:
        for name in ("standstill_kmh", "envelope_m", "grade_window_m"):
            if not getattr(self, name) > 0:
                raise InputError(f"cycle options: {name} must be > 0, got {getattr(self, name)!r}")
        for name in ("min_standstill_s", "min_interval_m", "stop_tolerance_m", "speed_margin_kmh", "time_margin", "length_tolerance"):
            if not getattr(self, name) >= 0:
                raise InputError(f"cycle options: {name} must be >= 0, got {getattr(self, name)!r}")
        if self.speed_cap_kmh is not None and not self.speed_cap_kmh > 0:
            raise InputError(f"cycle options: speed_cap_kmh must be > 0, got {self.speed_cap_kmh!r}")
        if self.budget_quantile is not None and not 0 <= self.budget_quantile <= 1:
            raise InputError(f"cycle options: budget quantile must be in [0, 1], got {self.budget_quantile!r}")


@dataclass(frozen=True, eq=False)
class RunStops:
    """Where and when one run stands at each stop (indices into its samples)."""

    position_m: np.ndarray
    arrival_s: np.ndarray
    departure_s: np.ndarray


def standstill_runs(cycle: Cycle, opts: CycleOptions) -> list[tuple[int, int]]:
    """(first, last) sample of every standstill of at least ``min_standstill_s``; the first
    and last samples always count as standstills (departure and arrival)."""
    still = cycle.speed_mps < opts.standstill_kmh * KMH
    edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
    runs = []
    t = cycle.time_s
    for a, b in zip(edges[::2], edges[1::2] - 1):
        if t[b] - t[a] >= opts.min_standstill_s or a == 0 or b == t.size - 1:
            runs.append((int(a), int(b)))
    if not runs or runs[0][0] != 0:
        runs.insert(0, (0, 0))
    if runs[-1][1] != t.size - 1:
        runs.append((t.size - 1, t.size - 1))
    return runs


def detect_stops(cycle: Cycle, opts: CycleOptions) -> RunStops:
    s = cycle.distance_m
    t = cycle.time_s
    merged: list[list[int]] = []
    for a, b in standstill_runs(cycle, opts):
        if merged and s[a] - s[merged[-1][1]] < opts.min_interval_m:
            merged[-1][1] = b  # creeping in a queue: one stop
        else:
            merged.append([a, b])
    pos = np.array([0.5 * (s[a] + s[b]) for a, b in merged])
    pos[0], pos[-1] = 0.0, s[-1]
    return RunStops(pos, np.array([t[a] for a, _ in merged]), np.array([t[b] for _, b in merged]))


def _align(stops: np.ndarray, runs: np.ndarray, tol: float) -> np.ndarray:
    """Monotone matching of stops to standstill positions (edit-distance DP): matching
    costs the distance (only within ``tol``), leaving a stop unmatched costs ``tol``,
    skipping a standstill (a signal, a queue) is free. Returns run index or -1 per stop."""
    n, m = stops.size, runs.size
    cost = np.full((n + 1, m + 1), np.inf)
    cost[0, :] = 0.0
    move = np.zeros((n + 1, m + 1), dtype=np.int8)  # 1 match, 2 stop unmatched, 3 skip run
    for i in range(1, n + 1):
        cost[i, 0] = cost[i - 1, 0] + tol
        move[i, 0] = 2
        d = np.abs(stops[i - 1] - runs)
        for j in range(1, m + 1):
            best, how = cost[i - 1, j] + tol, 2
            if d[j - 1] <= tol and cost[i - 1, j - 1] + d[j - 1] < best:
                best, how = cost[i - 1, j - 1] + d[j - 1], 1
            if cost[i, j - 1] < best:
                best, how = cost[i, j - 1], 3
            cost[i, j], move[i, j] = best, how
    match = np.full(n, -1)
    i, j = n, m
    while i > 0:
        how = move[i, j]
        if how == 1:
            match[i - 1] = j - 1
            i, j = i - 1, j - 1
        elif how == 2:
            i -= 1
        else:
            j -= 1
    return match


def match_stops(cycle: Cycle, positions: np.ndarray, opts: CycleOptions) -> RunStops:
    """Times at the given stop positions. Stops are matched to standstills in order (an
    alignment minimising the total distance, each pair within ``stop_tolerance_m``); a stop
    without a standstill takes the moment the run passes its position."""
    s, t = cycle.distance_m, cycle.time_s
    runs: list[list[int]] = []
    for a, b in standstill_runs(cycle, opts):
        if runs and s[a] - s[runs[-1][1]] < opts.min_interval_m:
            runs[-1][1] = b  # creeping in a queue or along the platform: one standstill
        else:
            runs.append([a, b])
    run_pos = np.array([0.5 * (s[a] + s[b]) for a, b in runs])
    match = _align(positions, run_pos, opts.stop_tolerance_m)
    arr, dep = np.empty(positions.size), np.empty(positions.size)
    moving = np.concatenate([[True], np.diff(s) > 0])
    for i, p in enumerate(positions):
        j = match[i]
        if j >= 0:
            arr[i], dep[i] = t[runs[j][0]], t[runs[j][1]]
        else:
            arr[i] = dep[i] = float(np.interp(p, s[moving], t[moving]))
    arr[0] = min(arr[0], t[0])
    dep[-1] = max(dep[-1], arr[-1])
    if np.any(np.diff(arr) <= 0):
        i = int(np.flatnonzero(np.diff(arr) <= 0)[0]) + 1
        raise InputError(f"cycle '{cycle.name}': stop {i} at {positions[i]:g} m is not reached after stop {i - 1}")
    return RunStops(positions.astype(float), arr, dep)


@dataclass(frozen=True, eq=False)
class CycleRoute:
    """A route made from recorded runs, with the runs' mean speed as reference."""

    route: Route
    reference_s_m: np.ndarray  # distance of the reference speed samples
    reference_v_mps: np.ndarray
    run_stops: list[RunStops] = field(repr=False)
    cycles: list[Cycle] = field(repr=False)

    def reference_at(self, s_m: np.ndarray) -> np.ndarray:
        return np.interp(s_m, self.reference_s_m, self.reference_v_mps)

    def reference_on(self, grid) -> np.ndarray:
        """The runs' speed at the nodes of ``grid`` (0 at its stops): the SCP's first
        reference when a recorded cycle is filtered."""
        v = self.reference_at(grid.s_m)
        v[grid.is_stop] = 0.0
        return v


def _aligned_distance(cycle: Cycle, stops: RunStops, target: np.ndarray) -> np.ndarray:
    """Map the run's distance piecewise-linearly so that its stops land on ``target``."""
    return np.interp(cycle.distance_m, stops.position_m, target)


def _route_grade(cycles, aligned, s_fine, opts) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The grade over the route's distance: each run's grade (recorded, or from its
    altitude) on its aligned distance, averaged over the runs that carry one, tabulated
    every half smoothing window (the route's grade is linear between its points)."""
    per_run = []
    for c, s in zip(cycles, aligned):
        g = c.grade_over_distance(opts.grade_window_m)
        if g is None:
            continue
        order = np.argsort(s, kind="stable")
        per_run.append(np.interp(s_fine, s[order], g[order]))
    if not per_run:
        return None, None
    mean = np.mean(per_run, axis=0)
    step = max(opts.grade_window_m / 2, 1.0)
    pos = np.unique(np.concatenate([np.arange(0.0, s_fine[-1], step), s_fine[-1:]]))
    return pos, np.interp(pos, s_fine, mean)


def cycles_to_route(cycles: list[Cycle], stop_positions_m: np.ndarray | None = None,
                    stop_dwell_s: np.ndarray | None = None, opts: CycleOptions | None = None,
                    name: str | None = None, signals: Signals | None = None) -> CycleRoute:
    """Build a route from one or several runs of one line (docs/method.md, section 7)."""
    opts = opts or CycleOptions()
    if not cycles:
        raise InputError("no cycle given")
    lengths = np.array([c.distance_m[-1] for c in cycles])
    ref_len = float(np.median(lengths))
    for c, length in zip(cycles, lengths):
        if abs(length - ref_len) > opts.length_tolerance * ref_len:
            raise InputError(
                f"run '{c.name}' is {length:.0f} m long, the runs' median is {ref_len:.0f} m "
                f"(tolerance {100 * opts.length_tolerance:g} %)")
    if stop_positions_m is not None:
        target = np.asarray(stop_positions_m, dtype=float)
        if target[-1] > ref_len * (1 + opts.length_tolerance):
            raise InputError(f"the last stop at {target[-1]:g} m lies beyond the runs' length {ref_len:.0f} m")
        # each run's own distance to the given stops is scaled to its length first
        run_stops = [match_stops(c, target * (c.distance_m[-1] / target[-1]), opts) for c in cycles]
    else:
        run_stops = [detect_stops(c, opts) for c in cycles]
        counts = [rs.position_m.size for rs in run_stops]
        for c, n in zip(cycles, counts):
            if n != counts[0]:
                raise InputError(f"run '{c.name}' has {n} stops, run '{cycles[0].name}' has {counts[0]}; "
                                 "give the stop positions to align them", option="stop_positions_m")
        target = np.mean([rs.position_m for rs in run_stops], axis=0)

    aligned = [_aligned_distance(c, rs, target) for c, rs in zip(cycles, run_stops)]
    # speed over distance on a 1 m grid, per run (moving samples only; 0 at the stops)
    s_fine = np.linspace(0.0, target[-1], max(2, int(np.ceil(target[-1])) + 1))
    speeds = []
    for c, s in zip(cycles, aligned):
        moving = c.speed_mps >= opts.standstill_kmh * KMH
        keep = moving & np.concatenate([[True], np.diff(s) > 0])
        xp = np.concatenate([target, s[keep]])
        fp = np.concatenate([np.zeros(target.size), c.speed_mps[keep]])
        order = np.argsort(xp, kind="stable")
        speeds.append(np.interp(s_fine, xp[order], fp[order]))
    speeds = np.array(speeds)
    reference = speeds.mean(axis=0)

    # speed limit: windowed maximum over the runs, widened by one window, plus the margin
    env = speeds.max(axis=0)
    n_bins = int(np.ceil(target[-1] / opts.envelope_m))
    bins = np.minimum((s_fine / opts.envelope_m).astype(int), n_bins - 1)
    bin_max = np.zeros(n_bins)
    np.maximum.at(bin_max, bins, env)
    widened = np.maximum(bin_max, np.maximum(np.append(bin_max[1:], 0), np.insert(bin_max[:-1], 0, 0)))
    vmax = widened + opts.speed_margin_kmh * KMH
    if opts.speed_cap_kmh is not None:
        vmax = np.minimum(vmax, opts.speed_cap_kmh * KMH)
    vmax = np.maximum(vmax, 1.0 * KMH)  # a limit must be positive even at a long standstill

    durations = np.array([rs.arrival_s[1:] - rs.departure_s[:-1] for rs in run_stops])
    if opts.budget_quantile is None:
        budget = durations.mean(axis=0)
    else:
        budget = np.quantile(durations, opts.budget_quantile, axis=0)
    recorded_dwell = np.mean([rs.departure_s - rs.arrival_s for rs in run_stops], axis=0)
    if signals is not None:
        # signal timings run on the trip's clock: the timetable is the runs' own (recorded
        # departures), so no time margin and the recorded dwell
        dwell = recorded_dwell
    else:
        budget = budget * (1 + opts.time_margin)
        dwell = recorded_dwell if stop_dwell_s is None else np.asarray(stop_dwell_s, dtype=float)
    bad = np.flatnonzero(budget <= 0)
    if bad.size:
        raise InputError(f"{interval_name(bad[0], target)} has no driving time in the cycle")
    grade_pos, grade = _route_grade(cycles, aligned, s_fine, opts)
    route = Route(
        stop_positions_m=target, budget_s=budget, dwell_s=dwell,
        speed_limit_positions_m=np.arange(n_bins) * opts.envelope_m, speed_limit_mps=vmax,
        grade_positions_m=grade_pos, grade_percent=grade, signals=signals, timetable=True,
        name=name or "+".join(c.name for c in cycles), source="cycle",
    )
    return CycleRoute(route=route, reference_s_m=s_fine, reference_v_mps=reference, run_stops=run_stops, cycles=list(cycles))
