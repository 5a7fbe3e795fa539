"""What ``socp day`` prints and writes: the table per trip, ``day.csv``, the joined route's
``profile.csv`` and ``charging.csv``, ``summary.json`` and ``day.png`` (the battery's energy
over the day's clock, the trips shaded, each charge marked).

A day's folder is a run's (``out_dir.py``: one family): the files of an earlier run or day
there that this day does not write are removed first."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from ..core.chargers import charger_stops, charging_table
from ..core.result import node_times_s
from ..model.units import KWH_J
from .atomic import save_figure, write_text
from .outputs import RUN_FILES, _holds_a_run
from .report import csv_text, recheck_words, summary_json

DAY_COLUMNS = ("trip", "route", "distance_km", "battery_energy_start_kwh", "battery_energy_end_kwh",
               "battery_energy_used_kwh", "stop_charged_energy_kwh", "layover_s", "layover_grid_energy_kwh",
               "layover_charged_energy_kwh", "energy_kwh_per_km", "driving_time_s", "battery_energy_lowest_kwh")


def day_text(dr, summary: dict | None = None) -> str:
    """The day's table: a row per trip, the day's totals, status and times."""
    s = dr.summary(sensitivities=False) if summary is None else summary
    g = dr.result.grid
    lines = [f"Day '{s['day']}': {s['trips_count']} trips, {s['distance_km']:.2f} km, {s['chargers']} charger"
             f"{'s' if s['chargers'] != 1 else ''}, {s['nodes']} nodes (ds {float(np.mean(g.ds_m)):.2f} m)", ""]
    head = (f"{'trip':>4}  {'route':<16}{'start kWh':>10}{'end kWh':>9}{'used kWh':>9}{'layover':>9}"
            f"{'charged':>9}{'kWh/km':>8}{'driving s':>10}{'lowest':>8}")
    lines.append(head)
    for r in s["trips"]:
        name = r["route"] if len(r["route"]) <= 15 else r["route"][:14] + "~"
        layover = f"{r['layover_s']:.0f} s" if r["layover_s"] else "-"
        charged = r["layover_charged_energy_kwh"] + r["stop_charged_energy_kwh"]
        lines.append(f"{r['trip']:>4}  {name:<16}{r['battery_energy_start_kwh']:>10.2f}{r['battery_energy_end_kwh']:>9.2f}"
                     f"{r['battery_energy_used_kwh']:>9.2f}{layover:>9}{charged:>9.2f}{r['energy_kwh_per_km']:>8.3f}"
                     f"{r['driving_time_s']:>10.1f}{r['battery_energy_lowest_kwh']:>8.2f}")
    lines += ["", f"Battery: {s['battery_energy_start_kwh']:.2f} kWh at the start, {s['battery_energy_end_kwh']:.2f} kWh at "
              f"the end, lowest {s['battery_energy_lowest_kwh']:.2f} kWh; used {s['battery_energy_used_kwh']:.2f} kWh "
              f"(start less end plus {s['charged_energy_kwh']:.2f} kWh charged, {s['grid_energy_kwh']:.2f} kWh from the grid)"]
    if "min_charger_kw" in s:
        how = "convex, one more variable" if s["min_charger_method"] == "convex" else "by bisection (fallback)"
        lines.append(f"Smallest common charger: {s['min_charger_kw']:.2f} kW ({how}); the day is driven at "
                     f"{s['charger_kw']:.2f} kW")
    elif "charger_kw" in s:
        lines.append(f"Every charger at {s['charger_kw']:.2f} kW")
    ver = recheck_words(dr.result.optimum)
    lines.append(f"Status: {s['status']} (converged {s['converged']}, {s['iterations']} SCP iterations); exact re-check: "
                 f"{ver}; largest relative violation {s['max_violation']:.1e}")
    time_line = f"Time: {s['solve_time_s']:.2f} s"
    if s.get("reference_solve_time_s"):
        time_line += f" (of which {s['reference_solve_time_s']:.2f} s the trips alone, the first reference)"
    if "one_trip_solve_time_s" in s:
        time_line += (f"; one trip alone {s['one_trip_solve_time_s']:.2f} s: the day took "
                      f"{s['day_over_one_trip_time']:.1f}x one trip's time")
    lines.append(time_line)
    for note in s["notes"]:
        lines.append(f"Note: {note}")
    return "\n".join(lines)


def day_csv(summary: dict) -> str:
    """``day.csv``: a row per trip (floats as the shortest text that reads back the same)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(DAY_COLUMNS)
    for r in summary["trips"]:
        writer.writerow([r[k] if isinstance(r[k], (str, int)) else repr(float(r[k])) for k in DAY_COLUMNS])
    return buf.getvalue()


def battery_path(dr) -> tuple[np.ndarray, np.ndarray]:
    """The battery energy (kWh) over the day's clock (s): on arrival at every node, and at
    each stop after what standing drains before its charge and after the charge."""
    res = dr.result
    g, ev = res.grid, res.optimum
    st = dr._stops_j()
    t = node_times_s(g, ev.v_mps, st["standing_s"])
    charging = np.zeros(g.stop_nodes.size)
    where, _, t_c = charger_stops(g.route, res.vehicle)
    charging[where] = t_c
    times, energy = [t], [ev.battery_j]
    k = g.stop_nodes
    arrive = t[k]
    times += [arrive + st["standing_s"] - charging, arrive + st["standing_s"]]
    energy += [np.where(charging > 0, st["low"], st["after"]), st["after"]]
    tt, ee = np.concatenate(times), np.concatenate(energy)
    order = np.argsort(tt, kind="stable")
    return tt[order], ee[order] / KWH_J


def day_figure(dr):
    """The battery's energy over the day's clock (hours), the trips shaded, the window's
    bounds dotted, each charge marked with its kWh at the battery terminals; below, the
    speed over the same clock."""
    from matplotlib.figure import Figure

    from .plots import mark_charges

    res = dr.result
    g, ev, veh = res.grid, res.optimum, res.vehicle
    s = dr.summary(sensitivities=False)
    st = dr._stops_j()
    fig = Figure(figsize=(12, 7))
    ax, ax_v = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [2.2, 1]})
    t_path, e_path = battery_path(dr)
    node_t = node_times_s(g, ev.v_mps, st["standing_s"])
    first = dr.joined.first_stop
    for i in range(dr.day.n_trips):
        a = node_t[g.stop_nodes[first[i]]] + (0.0 if i == 0 else st["standing_s"][first[i]])
        b = node_t[g.stop_nodes[first[i + 1]]]
        ax.axvspan(a / 3600, b / 3600, color="tab:blue", alpha=0.07 if i % 2 else 0.13, lw=0)
        ax.text((a + b) / 7200, 1.0, f"{i + 1}", transform=ax.get_xaxis_transform(), ha="center", va="bottom",
                fontsize=8, color="tab:blue")
        ax_v.axvspan(a / 3600, b / 3600, color="tab:blue", alpha=0.07 if i % 2 else 0.13, lw=0)
    ax.plot(t_path / 3600, e_path, color="tab:green", lw=1.2, label="battery energy")
    for bound, label in ((veh.battery_energy_min_j, "window"), (veh.battery_energy_max_j, None)):
        ax.axhline(bound / KWH_J, color="k", ls=":", lw=0.8, label=label)
    floor = max(veh.battery_end_min_j, veh.battery_energy_min_j)
    if floor > veh.battery_energy_min_j:
        ax.axhline(floor / KWH_J, color="tab:red", ls=":", lw=0.8, label="end floor")
    table = charging_table(g, veh, ev)
    if table is not None:
        at = node_t[g.stop_nodes[table["stop"]]] + st["standing_s"][table["stop"]]
        mark_charges(ax, table, x=at / 3600)
    ax.set_ylabel("battery (kWh)")
    power = f", every charger {s['charger_kw']:.1f} kW" if "charger_kw" in s else ""
    if "min_charger_kw" in s:
        power = f", smallest common charger {s['min_charger_kw']:.1f} kW (driven at {s['charger_kw']:.1f} kW)"
    ax.set_title(f"{s['day']}: {s['trips_count']} trips (shaded, numbered){power}; used "
                 f"{s['battery_energy_used_kwh']:.1f} kWh, charged {s['charged_energy_kwh']:.1f} kWh, lowest "
                 f"{s['battery_energy_lowest_kwh']:.1f} kWh; " + ("verified" if res.verified else "NOT verified"),
                 fontsize=10, pad=14)
    ax.legend(loc="upper right", fontsize=8)
    leave = node_t[g.stop_nodes] + st["standing_s"]  # standing still until the departure
    tv = np.concatenate([node_t, leave])
    order = np.argsort(tv, kind="stable")
    ax_v.plot(tv[order] / 3600, np.concatenate([ev.v_mps, np.zeros(leave.size)])[order] * 3.6, color="tab:blue", lw=0.6)
    ax_v.set_ylabel("speed (km/h)")
    ax_v.set_xlabel("time of the day's clock (h from the first departure)")
    ax_v.set_ylim(bottom=0)
    for a in (ax, ax_v):
        a.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def write_day_outputs(dr, out_dir: Path, plot: bool = True, summary: dict | None = None,
                      removed: list | None = None) -> list[Path]:
    """``day.csv``, ``profile.csv`` (the joined route on the node grid), ``charging.csv``
    (with chargers), ``summary.json`` and ``day.png``; returns the paths written."""
    out_dir = Path(out_dir)
    s = dr.summary(sensitivities=False) if summary is None else summary
    res = dr.result
    charging = charging_table(res.grid, res.vehicle, res.optimum)
    writes = ["day.csv", "profile.csv", "summary.json"] + (["charging.csv"] if charging is not None else []) + (
        ["day.png"] if plot else [])
    stale = [out_dir / n for n in RUN_FILES if n not in writes and (out_dir / n).exists()] if _holds_a_run(out_dir) else []
    for path in stale:
        path.unlink()
    if removed is not None:
        removed += stale
    written = []
    for name, text in (("day.csv", lambda: day_csv(s)), ("profile.csv", lambda: csv_text(res.profile_table())),
                       ("charging.csv", lambda: csv_text(charging)), ("summary.json", lambda: summary_json(res, s) + "\n")):
        if name in writes:
            write_text(out_dir / name, text())
            written.append(out_dir / name)
    if plot:
        save_figure(day_figure(dr), out_dir / "day.png")
        written.append(out_dir / "day.png")
    return written


__all__ = ["DAY_COLUMNS", "battery_path", "day_csv", "day_figure", "day_text", "write_day_outputs"]
