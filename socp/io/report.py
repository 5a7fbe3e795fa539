"""Human-readable summary (the paper's Table IV) and the files a run writes, atomically."""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from ..core.result import Result, time_cycle

TABLE_ROWS = [  # (label, key, format)
    ("Fuel (MJ)", "fuel_mj", "{:.2f}"),
    ("Fuel (l/100 km)", "fuel_l_per_100km", "{:.2f}"),
    ("Driving time (s)", "driving_time_s", "{:.1f}"),
    ("Total time with dwell (s)", "total_time_s", "{:.1f}"),
    ("Braking energy (kWh)", "braking_energy_kwh", "{:.3f}"),
    ("Drag energy (kWh)", "drag_energy_kwh", "{:.3f}"),
    ("Max speed (km/h)", "max_speed_kmh", "{:.1f}"),
    ("Mean speed (km/h)", "mean_speed_kmh", "{:.1f}"),
    ("EGU energy (kWh)", "egu_energy_kwh", "{:.3f}"),
]


def summary_text(result: Result) -> str:
    s = result.summary()
    ref = s["reference"]
    lines = [f"Route '{s['route']}': {s['distance_m'] / 1e3:.2f} km, {len(s['interval_times_s'])} intervals, "
             f"{s['nodes']} nodes (ds {s['ds_m']:.2f} m)", ""]
    w = max(len(r[0]) for r in TABLE_ROWS) + 2
    lines.append(f"{'':<{w}}{'reference':>14}{'optimum':>14}")
    for label, key, fmt in TABLE_ROWS:
        rv = fmt.format(ref[key]) if key in ref else "-"
        ov = fmt.format(s[key]) if s.get(key) is not None else "-"
        lines.append(f"{label:<{w}}{rv:>14}{ov:>14}")
    if not ref["drivable"]:
        lines.append(f"  reference not drivable: {ref['reason']}")
    if "fuel_mj" in ref and s.get("fuel_mj") is not None:
        lines.append(f"  fuel saved against the reference: {100 * (1 - s['fuel_mj'] / ref['fuel_mj']):.1f} %")
    lines += ["", "SCP iterations (eq. 25: sum |v_r - v*| ds / s_f)",
              f"{'it':>3}{'delta m/s':>12}{'model fuel MJ':>15}{'IPM its':>9}{'solve s':>9}{'rows':>9}  status"]
    for it in s["history"]:
        lines.append(f"{it['iteration']:>3}{it['delta_mps']:>12.2e}{it['objective_mj']:>15.4f}"
                     f"{it['ipm_iterations']:>9}{it['solve_time_s']:>9.3f}{it['rows']:>9}  {it['status']}")
    ver = "clean" if s["verified"] else "FAILED: " + result.optimum.verification.describe() if result.optimum.verification else "not run"
    lines += ["", f"Status: {s['status']} (converged {s['converged']}, eps {s['eps_mps']:g} m/s); "
              f"exact re-check: {ver}; largest relative violation {s['max_violation'] or 0:.1e}",
              f"Time: {s['solve_time_s']:.2f} s total (assembly {s['assembly_time_s']:.2f} s, "
              f"Clarabel {s['clarabel_time_s']:.2f} s, updates {s['update_time_s']:.3f} s)"]
    if not result.optimum.drivable:
        lines.append(f"Optimum not drivable: {result.optimum.reason}")
    return "\n".join(lines)


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value)}")


def summary_json(result: Result, summary: dict | None = None) -> str:
    def clean(x):
        if isinstance(x, float) and not np.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, list):
            return [clean(v) for v in x]
        return x

    return json.dumps(clean(summary if summary is not None else result.summary()), indent=2, default=_json_default)


def atomic_path(path: Path, suffix: str = ".tmp"):
    """A temporary file beside ``path`` with the usual permissions; rename it over ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(fd, 0o666 & ~umask)
    return fd, tmp


def write_atomic(path: Path, text: str) -> None:
    """Write to a temporary file beside ``path`` and rename it, so no half file is left."""
    fd, tmp = atomic_path(path)
    try:
        with os.fdopen(fd, "w", newline="") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def csv_text(columns: dict[str, np.ndarray], fmt: str = "{:.6g}") -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    names = list(columns)
    writer.writerow(names)
    for row in zip(*(columns[n] for n in names)):
        writer.writerow(["" if (isinstance(x, float) and np.isnan(x)) else fmt.format(x) for x in row])
    return buf.getvalue()


def filter_text(fr) -> str:
    s = fr.summary()
    lines = [summary_text(fr.result), "", "Backward simulation (time domain, every step of the cycle):"]
    for c, rep in zip(fr.cycle_route.cycles, fr.original_reports):
        lines.append(f"  original '{c.name}': {rep.describe()}")
    lines.append(f"  filtered: {fr.filtered_report.describe()}")
    for d in s["relaxations"]:
        lines.append(f"  stretched interval {d['interval']} ({d['from_m']:.0f} m -> {d['to_m']:.0f} m): budget "
                     f"{d['budget_s']:.1f} s -> {d['relaxed_budget_s']:.1f} s (minimum {d['min_time_s']:.1f} s)")
    arr_f, arr_o = s["filtered_stop_arrival_times_s"], s["original_stop_arrival_times_s"]
    late = max(a - b for a, b in zip(arr_f, arr_o))
    lines.append(f"Stops: {len(arr_f)}; filtered arrival vs original: at most {late:+.1f} s; "
                 f"duration {s['filtered_duration_s']:.0f} s vs {s['original_duration_s']:.0f} s")
    return "\n".join(lines)


def write_filter_outputs(fr, out_dir: Path, plot: bool = True) -> list[Path]:
    """The filtered cycle, profile, summary, and both figures."""
    out_dir = Path(out_dir)
    written = write_outputs(fr.result, out_dir, plot=plot, summary=fr.summary(),
                            cycle=(fr.filtered.time_s, fr.filtered.speed_mps))
    if plot:
        from .plots import plot_filter

        path = out_dir / "filter.png"
        plot_filter(fr, path)
        written.append(path)
    return written


def write_outputs(result: Result, out_dir: Path, plot: bool = True, summary: dict | None = None,
                  cycle: tuple[np.ndarray, np.ndarray] | None = None) -> list[Path]:
    """Profile CSV, 1 Hz cycle CSV, summary JSON (and figure); each file written atomically."""
    out_dir = Path(out_dir)
    written = []
    path = out_dir / "profile.csv"
    write_atomic(path, csv_text(result.profile_table()))
    written.append(path)
    t, v = cycle if cycle is not None else time_cycle(result.grid, result.speed_mps)
    path = out_dir / "cycle.csv"
    write_atomic(path, csv_text({"time_s": t, "speed_kmh": v * 3.6}, fmt="{:.4f}").replace(".0000,", ","))
    written.append(path)
    path = out_dir / "summary.json"
    write_atomic(path, summary_json(result, summary) + "\n")
    written.append(path)
    if plot:
        from .plots import plot_result

        path = out_dir / "profile.png"
        plot_result(result, path)
        written.append(path)
    return written
