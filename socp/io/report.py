"""Text tables (the paper's Table IV, the filter's backward simulation, the DP comparison),
CSV text and the summary JSON. Writing files is :mod:`socp.io.outputs`' job."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np

from ..core.result import Result
from . import powertrains


def table_rows(vehicle) -> list:
    """The text table's rows for a vehicle: its powertrain's (``powertrains/``) around the
    shared ones. A row is shown when the optimum or the reference has its figure."""
    words = powertrains.of(vehicle)
    battery = powertrains.BATTERY_ROWS if words.battery_rows(vehicle) else ()
    return [*words.head_rows, *powertrains.DRIVING_ROWS, *words.source_rows, *battery, *words.cost_rows]


# The rows of a route's chargers (socp/core/chargers.py), where the bus charged at them.
CHARGER_ROWS = (
    powertrains.Row("Chargers: grid (kWh)", "grid_energy_kwh", "{:.3f}"),
    powertrains.Row("Chargers: battery (kWh)", "charged_energy_kwh", "{:.3f}"),
    powertrains.Row("Charging cost (EUR)", "charging_cost_eur", "{:.2f}"),
    powertrains.Row("Common charger (kW)", "charger_power_kw", "{:.2f}"),
)


def summary_text(result: Result) -> str:
    s = result.summary()
    ref = s["reference"]
    halts = int(result.grid.route.signal_stop.sum())
    intervals = len(s["interval_times_s"])
    lines = [f"Route '{s['route']}': {s['distance_m'] / 1e3:.2f} km, {intervals} intervals"
             + (f" (split by {halts} halts at red signals)" if halts else "")
             + f", {s['nodes']} nodes (ds {s['ds_m']:.2f} m)", ""]
    veh = result.vehicle
    words = powertrains.of(veh)
    rows = table_rows(veh) + (list(CHARGER_ROWS) if "grid_energy_kwh" in s else [])  # a route's chargers
    w = max(len(r.label) for r in rows + list(powertrains.BATTERY_ROWS)) + 2
    lines.append(f"{'':<{w}}{'reference':>14}{'optimum':>14}")
    for label, key, fmt in ((r.label, r.key, r.fmt) for r in rows):
        if key not in s and key not in ref:
            continue
        rv = fmt.format(ref[key]) if key in ref else "-"
        ov = fmt.format(s[key]) if s.get(key) is not None else "-"
        lines.append(f"{label:<{w}}{rv:>14}{ov:>14}")
    if not ref["drivable"]:
        lines.append(f"  reference not drivable: {ref['reason']}")
    head = words.headline
    mine, theirs = head.of(s), head.of(ref)
    if theirs and mine is not None:
        lines.append(f"  {head.label} saved against the reference: {100 * (1 - mine / theirs):.1f} %")
    header = words.objective_header(veh)
    unit_kj = words.objective_unit(veh)[1]
    wo = max(15, len(header) + 2)
    lines += ["", "SCP iterations (eq. 25: sum |v_r - v*| ds / s_f)",
              f"{'it':>3}{'delta m/s':>12}{header:>{wo}}{'IPM its':>9}{'solve s':>9}{'rows':>9}  status"]
    for it in s["history"]:
        value = it["objective_mj"] if unit_kj == 1e3 else it["objective_mj"] * 1e3 / unit_kj  # in the header's unit
        lines.append(f"{it['iteration']:>3}{it['delta_mps']:>12.2e}{value:>{wo}.4f}"
                     f"{it['ipm_iterations']:>9}{it['solve_time_s']:>9.3f}{it['rows']:>9}  {it['status']}"
                     + ("" if it.get("step", "plain") == "plain" else f" ({it['step']})"))
    ver = recheck_words(result.optimum)
    lines += ["", f"Status: {s['status']} (converged {s['converged']}, eps {s['eps_mps']:g} m/s); "
              f"exact re-check: {ver}; largest relative violation {s['max_violation'] or 0:.1e}",
              f"Time: {s['solve_time_s']:.2f} s total (assembly {s['assembly_time_s']:.2f} s, "
              f"Clarabel {s['clarabel_time_s']:.2f} s, updates {s['update_time_s']:.3f} s)"]
    if not result.optimum.drivable:
        lines.append(f"Optimum not drivable: {result.optimum.reason}")
    lines += [f"Note: {note}" for note in s["notes"]]
    return "\n".join(lines)


def recheck_words(optimum) -> str:
    """The status line's word on the exact re-check: what failed, never "FAILED" over a
    passing list (a profile the drivability check refuses says so instead)."""
    check = optimum.verification
    if optimum.verified:
        return "clean"
    if check is not None and not check.ok:
        return "FAILED: " + check.describe()
    if not optimum.drivable:
        return "not run on a drivable split (the profile is not drivable, below)"
    return "not run"


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value)}")


def headline_figure(fig: dict, vehicle) -> tuple[str, float, str]:
    """The figure ``vehicle``'s powertrain is judged by (``powertrains/``): its label, its
    value in ``fig`` (NaN where it has none, e.g. an undrivable profile) and its unit."""
    head = powertrains.of(vehicle).headline
    value = head.of(fig)
    return head.label, float("nan") if value is None else value, head.unit


def signals_text(result: Result) -> str:
    """How the signals were met: the price, then a line per signal."""
    rep = result.signal_report
    s = result.summary(reference=False)
    label, with_, unit = headline_figure(s, result.vehicle)
    _, without, _ = headline_figure(rep.figures_without, result.vehicle)
    rows = rep.signals
    halted = [r for r in rows if r.stopped]
    on_green = sum(r.outside_green_s <= 1e-6 for r in rows)
    lines = [f"Signals: {len(rows)}; passed on green (checked against the signal timings): {on_green}; "
             f"halted at red until green: {len(halted)}",
             f"  price of the signals: {label} {with_:.3f} {unit} against {without:.3f} {unit} without them "
             f"({with_ - without:+.3f} {unit}, {100 * (with_ / without - 1):+.1f} %); {len(rep.trials)} trial solves "
             f"choosing the windows in {rep.time_s:.1f} s (the choices between them {rep.choice_time_s:.2f} s)",
             f"  {'#':>3}{'at m':>8}{'green window s':>20}{'passes s':>10}{'km/h':>7}  stopped{'wait s':>8}"]
    for r in rows:
        window = f"{r.green_from_s:.1f}-{r.green_to_s:.1f}"
        lines.append(f"  {r.signal:>3}{r.position_m:>8.0f}{window:>20}{r.passing_time_s:>10.1f}"
                     f"{r.speed_kmh:>7.1f}  {'yes' if r.stopped else 'no':>7}{r.wait_s:>8.1f}")
    return "\n".join(lines)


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


def _round_trip(x) -> str:
    """The shortest text that reads back as the same float (integers as integers), so a
    result can be re-checked from the file at the tolerances the project claims."""
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return repr(float(x))


def csv_text(columns: dict[str, np.ndarray], fmt: str | None = None) -> str:
    """CSV of equal-length columns; ``fmt`` (e.g. ``"{:.4f}"``) or round-trip floats; NaN
    as an empty cell."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    names = list(columns)
    writer.writerow(names)
    writer.writerows(zip(*(_column_text(columns[n], fmt) for n in names)))
    return buf.getvalue()


def _column_text(column, fmt: str | None) -> list[str]:
    """One column's cells. A float column is read as Python floats in one step (a 2 m
    profile has 10^5 cells: a numpy scalar apiece cost most of ``socp run``'s writing)."""
    text = _round_trip if fmt is None else fmt.format
    if isinstance(column, np.ndarray) and column.dtype.kind == "f":
        text = repr if fmt is None else text  # repr of a Python float is the round trip
        return ["" if x != x else text(x) for x in column.tolist()]
    return ["" if (isinstance(x, float) and np.isnan(x)) else text(x) for x in column]


def filter_text(fr) -> str:
    s = fr.summary()
    lines = [summary_text(fr.result), "", "Backward simulation (time domain, every step of the cycle):"]
    if fr.result.signal_report is not None:
        lines[1:1] = ["", signals_text(fr.result)]
    for c, rep in zip(fr.cycle_route.cycles, fr.original_reports):
        lines.append(f"  original '{c.name}': {rep.describe()}")
    lines.append(f"  filtered: {fr.filtered_report.describe()}")
    for d in s["relaxations"]:
        lines.append(f"  stretched interval {d['interval'] + 1} ({d['from_m']:.0f} m -> {d['to_m']:.0f} m): budget "
                     f"{d['budget_s']:.1f} s -> {d['relaxed_budget_s']:.1f} s (minimum {d['min_time_s']:.1f} s)")
    arr_f, arr_o = s["filtered_stop_arrival_times_s"], s["original_stop_arrival_times_s"]
    late = max(a - b for a, b in zip(arr_f, arr_o))
    lines.append(f"Stops: {len(arr_f)}; filtered arrival vs original: at most {late:+.1f} s; "
                 f"duration {s['filtered_duration_s']:.0f} s vs {s['original_duration_s']:.0f} s")
    return "\n".join(lines)


def written_text(written, removed=()) -> str:
    """The line that says which files a command wrote (and which of an earlier run it removed)."""
    text = "Wrote " + ", ".join(str(p) for p in written)
    if removed:
        text += f" (removed {', '.join(p.name for p in removed)} of an earlier run)"
    return text


def dp_comparison_text(out: dict) -> str:
    """The table of ``socp validate-dp``: ``out`` as returned by :func:`socp.apps.dp.compare`.
    Its figures are the powertrain's own objective, named with its unit (fuel MJ, hydrogen kg,
    battery energy kWh, energy cost EUR), at four significant decimals at least."""
    scp, dp = out["scp"], out["dp"]
    yes = lambda b: "yes" if b else "NO"  # noqa: E731
    what = out.get("objective", {"label": "fuel", "key": "fuel_mj", "unit": "MJ"})
    label, unit = what["label"], what["unit"]
    ref = abs(scp["objective"])
    decimals = max(4, 4 - int(math.floor(math.log10(ref)))) if math.isfinite(ref) and ref > 0 else 4
    head = f"{label} ({unit})"
    width = max(11, len(head) + 2)
    num = lambda x: f"{x:{width}.{decimals}f}"  # noqa: E731
    if dp["battery_state"]:
        low, high = dp["battery_grid_kwh"]
        span = (f"+-{dp['battery_range_kwh']:.2f} kWh" if math.isclose(-low, high, rel_tol=1e-12)
                else f"{low:+.2f} to {high:+.2f} kWh of the start charge")
        battery = f"{dp['n_battery']} battery points ({dp['battery_step_kj']:.1f} kJ apart over {span})"
    else:
        battery = dp["states"]
    lines = [
        f"{out['route']}: {out['distance_m']:.0f} m, {out['intervals']} interval(s), ds {out['ds_m']:.2f} m, {out['nodes']} nodes",
        "",
        f"{'':34s}{head:>{width}s}{'run time (s)':>14s}{'verified':>10s}",
        f"{'SCP, convexified (exact re-eval.)':34s}{num(scp['objective'])}{scp['run_time_s']:14.2f}{yes(scp['verified']):>10s}",
        f"{'DP, original model (exact split)':34s}{num(dp['objective'])}{dp['run_time_s']:14.2f}{yes(dp['verified']):>10s}",
        f"{'DP, its own power split':34s}{num(dp['objective_own_split'])}{'':14s}{yes(dp['own_split_verified']):>10s}",
        f"{'DP profile stretched to budgets':34s}{num(dp['objective_stretched'])}{'':14s}{yes(dp['stretched_verified']):>10s}",
        "",
        f"gap DP - SCP: {out['gap_percent']:+.3f} % of the SCP {label} (own split {out['gap_own_split_percent']:+.3f} %, "
        f"stretched {out['gap_stretched_percent']:+.3f} %)",
        f"DP grid: {dp['n_speed']} speed levels (up to {dp['max_levels_per_node']} per node), {battery}, "
        f"{dp['n_dp_solves']} DP passes",
        f"DP time slack per interval: {', '.join(f'{s:.3f}' for s in dp['slack_s'])} s "
        f"(multipliers {', '.join(f'{m:.1f}' for m in dp['mu_kw'])} kW; first-order "
        f"{label if label.endswith('cost') else label + ' cost'} {dp['slack_objective']:.{decimals}f} {unit})",
        f"run time DP / SCP: {out['run_time_ratio_dp_over_scp']:.0f}x",
    ]
    return "\n".join(lines)
