"""Figures: a run's profile (like the paper's Fig. 3), a filtered cycle (a sweep's fuel: ``sweep_plots.py``).

Each is built on its own :class:`matplotlib.figure.Figure` and saved: pyplot is never
imported, so the user's backend and open figures are left alone. matplotlib is imported
only when a figure is drawn (``--no-plot`` runs never load it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..model.units import KWH_J

from ..core.chargers import charging_table
from ..core.result import Result
from . import powertrains
from .atomic import save_figure
from .report import headline_figure
from .sweep_plots import fuel_figure, plot_sweep  # noqa: F401 - the figures of a sweep, named here too


def plot_result(result: Result, path: Path) -> None:
    """Speed over distance (v_max shaded, reference dash-dotted, optimum solid), then
    battery energy, the power split and the panels of the powertrain's own (``powertrains/``)."""
    from matplotlib.figure import Figure

    s_km = result.distance_m / 1e3
    g = result.grid
    words = powertrains.of(result.vehicle)
    panels = words.panels
    fig = Figure(figsize=(12, 8.5 + 2.0 * len(panels)))
    axes = fig.subplots(3 + len(panels), 1, sharex=True,
                        gridspec_kw={"height_ratios": [2.2, 1, 1.3] + [1.0] * len(panels)})
    ax = axes[0]
    vmax = np.where(g.is_stop, np.nan, g.v_max_mps * 3.6)
    ax.fill_between(s_km, 0, vmax, step=None, color="0.88", label="speed limit $v_{max}$")
    ax.plot(s_km, result.reference.v_mps * 3.6, "-.", color="tab:gray", lw=1.2, label="initial reference")
    ax.plot(s_km, result.speed_mps * 3.6, "-", color="tab:blue", lw=1.6, label="optimum (filtered)")
    ax.plot(s_km[g.stop_nodes], np.zeros(g.stop_nodes.size), "v", color="k", ms=5, label="stops")
    _mark_signals(ax, result)
    ax.set_ylabel("speed (km/h)")
    ax.set_ylim(0, np.nanmax(vmax) * 1.08)
    summary = result.summary()
    head = words.headline
    ref_value = head.of(summary["reference"])
    title = f"{g.route.name}: {_headline(summary, result.vehicle)}"
    if ref_value:
        title += f" (reference {head.fmt.format(ref_value)} {head.unit})"
    title += f", {summary['iterations']} SCP iterations, " + ("verified" if result.verified else "NOT verified")
    ax.set_title(title)
    ax.legend(loc="upper right", ncol=4, fontsize=8)
    ev = result.optimum
    if ev.drivable:
        _battery_panel(axes[1], s_km, ev.battery_j / KWH_J, result.vehicle)
        mark_charges(axes[1], charging_table(g, result.vehicle, ev))
        s_mid = 0.5 * (s_km[:-1] + s_km[1:])
        dt = 2 * g.ds_m / (ev.v_mps[:-1] + ev.v_mps[1:])
        lines = [(line.force(ev), line.label, line.color, 1) for line in words.power_lines]
        lines += [(ev.f_b_n, "battery", "tab:green", 1), (ev.f_m_n, "EM (wheel)", "tab:blue", 1),
                  (ev.f_m_n - ev.f_t_n, "brakes", "k", -1)]
        for force, label, color, sign in lines:
            axes[2].plot(s_mid, sign * force * g.ds_m / dt / 1e3, lw=0.9, label=label, color=color)
        axes[2].legend(loc="upper right", ncol=4, fontsize=8)
        for ax, panel in zip(axes[3:], panels):
            panel.draw(ax, result)
    axes[1].set_ylabel("battery (kWh)")
    axes[2].set_ylabel("mean power (kW)")
    for ax, panel in zip(axes[3:], panels):
        ax.set_ylabel(panel.ylabel)
    axes[-1].set_xlabel("distance (km)")
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)


def _headline(fig: dict, vehicle) -> str:
    """``"fuel 100.9 MJ"``: the powertrain's headline figure, as titles say it."""
    head = powertrains.of(vehicle).headline
    value = head.of(fig)
    return f"{head.label} " + ("-" if value is None else head.fmt.format(value)) + f" {head.unit}"


def _battery_panel(ax, s_km: np.ndarray, energy_kwh: np.ndarray, vehicle) -> None:
    """The battery energy over distance, scaled to what moves: the axis spans the energy's
    own range (a large pack's window would flatten it into a line), the window's bounds
    drawn where they fall near it."""
    ax.plot(s_km, energy_kwh, color="tab:green")
    lo, hi = float(np.min(energy_kwh)), float(np.max(energy_kwh))
    pad = 0.08 * max(hi - lo, 1e-3 * max(abs(hi), 1.0))
    for bound in (vehicle.battery_energy_min_j / KWH_J, vehicle.battery_energy_max_j / KWH_J):
        if lo - pad <= bound <= hi + pad:
            ax.axhline(bound, color="k", ls=":", lw=0.8)
    ax.set_ylim(lo - pad, hi + pad)


def mark_charges(ax, table, x=None) -> None:
    """Each charge of a route's charger over a battery panel: a bar from the arrival to the
    departure energy at the stop (at ``x``, default its position in km), its kWh at the
    battery terminals written beside it; ``table`` is ``charging.csv``'s (None: no charger)."""
    if table is None or not len(table["stop"]):
        return
    x = table["position_m"] / 1e3 if x is None else np.asarray(x, float)
    lo, hi = table["battery_arrival_kwh"], table["battery_departure_kwh"]
    ax.vlines(x, lo, hi, color="tab:orange", lw=2.5, label="charge (kWh at the battery terminals)", zorder=4)
    ax.plot(x, hi, "^", color="tab:orange", ms=5, zorder=5)
    many = len(x) > 12  # label only the charges that stand out
    for xi, top, kwh in zip(x, hi, table["charged_energy_kwh"]):
        if not many or kwh >= 0.5 * float(np.max(table["charged_energy_kwh"])):
            ax.annotate(f"+{kwh:.1f}", (xi, top), textcoords="offset points", xytext=(2, 3), fontsize=7,
                        color="tab:orange")
    ax.legend(loc="lower left", fontsize=8)


def _mark_signals(ax, result: Result) -> None:
    """Signals as vertical lines over a speed-distance axis: green where passed, red where
    the bus halted until green."""
    sig = result.grid.route.signals
    if sig is None:
        return
    rows = result.signal_report.signals if result.signal_report is not None else []
    halted = {r.signal for r in rows if r.stopped}
    labelled = set()
    for i in range(sig.n):
        label = "signal (halted at red)" if (i + 1) in halted else "signal (passed on green)"
        ax.axvline(sig.position_m[i] / 1e3, color="tab:red" if (i + 1) in halted else "tab:green", lw=0.9, ls="--",
                   alpha=0.8, label=None if label in labelled else label)  # each kind once in the legend
        labelled.add(label)


def on_filtered_clock(fr, run: int) -> np.ndarray | None:
    """The times of run ``run``'s samples on the filtered cycle's clock: each stop's arrival
    and departure moved onto the filtered ones, linear in between (the filtered cycle keeps
    a timetable with a margin, so on its own clock a run drifts ahead, 26 s at Braunschweig's
    end). None when the run's stops are not the filtered cycle's."""
    c, stops = fr.cycle_route.cycles[run], fr.cycle_route.run_stops[run]
    arrive, leave = fr.filtered_arrivals_s(), fr.filtered_departures_s()
    if stops.arrival_s.size != arrive.size:
        return None
    t0 = c.time_s[0]
    knots = np.column_stack([stops.arrival_s, np.maximum(stops.departure_s, stops.arrival_s)]).ravel() - t0
    onto = np.column_stack([arrive, np.maximum(leave, arrive)]).ravel()
    t = c.time_s - t0
    out = np.interp(t, knots, onto)
    before, after = t < knots[0], t > knots[-1]  # outside the stops: the run's own pace
    out[before] = onto[0] + (t[before] - knots[0])
    out[after] = onto[-1] + (t[after] - knots[-1])
    return out


def filter_figure(fr):
    """Original vs filtered speed over time (the original on the filtered clock, aligned at
    every stop) and over distance, with the stops."""
    from matplotlib.figure import Figure

    cr, res = fr.cycle_route, fr.result
    fig = Figure(figsize=(12, 7.5))
    ax_t, ax_s = fig.subplots(2, 1)
    aligned = True
    for i, c in enumerate(cr.cycles):
        t = on_filtered_clock(fr, i)
        aligned &= t is not None
        t = c.time_s - c.time_s[0] if t is None else t
        label = "original" if len(cr.cycles) == 1 else ("runs" if i == 0 else None)
        if label and aligned:
            label += " (its clock aligned with the filtered one at each stop)"
        ax_t.plot(t, c.speed_mps * 3.6, color="tab:gray", lw=0.9, alpha=0.8 if len(cr.cycles) == 1 else 0.4, label=label)
    ax_t.plot(fr.filtered.time_s, fr.filtered.speed_mps * 3.6, color="tab:blue", lw=1.3, label="filtered")
    arr = fr.filtered_arrivals_s()
    ax_t.plot(arr, np.zeros_like(arr), "v", color="k", ms=5, label="stops (filtered arrival)")
    s_orig = fr.summary()
    ax_t.set_title(
        f"{res.grid.route.name}: original not followable at {s_orig['original_unfollowable_samples']} samples, "
        f"filtered at {s_orig['filtered_unfollowable_samples']}; {_headline(s_orig, res.vehicle)}, "
        + ("verified" if res.verified else "NOT verified"))
    ax_t.set_xlabel("time on the filtered cycle's timetable (s)" if aligned else "time (s)")
    ax_t.set_ylabel("speed (km/h)")
    ax_t.legend(loc="upper right", fontsize=8, ncol=3)
    s_km = res.distance_m / 1e3
    g = res.grid
    ax_s.fill_between(s_km, 0, np.where(g.is_stop, np.nan, g.v_max_mps * 3.6), color="0.9", label="speed limit (envelope + margin)")
    ax_s.plot(cr.reference_s_m / 1e3, cr.reference_v_mps * 3.6, "-.", color="tab:gray", lw=1.0, label="original (mean of runs)" if len(cr.cycles) > 1 else "original")
    ax_s.plot(s_km, res.speed_mps * 3.6, color="tab:blue", lw=1.3, label="filtered")
    ax_s.plot(s_km[g.stop_nodes], np.zeros(g.stop_nodes.size), "v", color="k", ms=5, label="stops")
    _mark_signals(ax_s, res)
    ax_s.set_xlabel("distance (km)")
    ax_s.set_ylabel("speed (km/h)")
    ax_s.legend(loc="upper right", fontsize=8, ncol=4)
    for a in (ax_t, ax_s):
        a.grid(alpha=0.3)
        a.set_ylim(bottom=0)
    ax_t.set_ylim(top=ax_t.get_ylim()[1] * 1.12)  # room for the legend above the highest peak
    fig.tight_layout()
    return fig


def plot_filter(fr, path: Path) -> None:
    """``filter.png``: :func:`filter_figure`, saved."""
    save_figure(filter_figure(fr), path)


def plot_signals(result: Result, path: Path, recorded=()) -> None:
    """Distance over time, the signals' green windows as bars at their positions (red in
    between): the filtered bus, the optimum without signals, and any recorded runs."""
    from matplotlib.figure import Figure

    from ..core.result import node_times_s, schedule_dwell_s

    g, rep = result.grid, result.signal_report
    sig = g.route.signals
    v = result.speed_mps
    dwell = schedule_dwell_s(g, v)
    t_arr = node_times_s(g, v, dwell)
    leave = np.zeros(g.n_nodes)
    leave[g.stop_nodes] = dwell
    # the trajectory: arrival at every node, and departure after a wait there
    order = np.argsort(np.concatenate([t_arr, t_arr + leave]), kind="stable")
    t_path = np.concatenate([t_arr, t_arr + leave])[order]
    s_path = np.concatenate([result.distance_m, result.distance_m])[order]
    fig = Figure(figsize=(12, 7))
    ax = fig.subplots()
    t_end = float(t_path[-1]) * 1.02
    for i in range(sig.n):
        y = sig.position_m[i] / 1e3
        ax.axhline(y, color="tab:red", lw=2.5, alpha=0.5, zorder=1)
        for n in sig.windows_meeting(i, 0.0, t_end):
            a, b = sig.window(i, n)
            ax.plot([a, min(b, t_end)], [y, y], color="tab:green", lw=4, solid_capstyle="butt", zorder=2)
    for k, c in enumerate(recorded):
        ax.plot(c.time_s - c.time_s[0], c.distance_m / 1e3, color="0.6", lw=0.9,
                label="recorded" if k == 0 else None, zorder=3)
    if rep.without_time_s is not None:
        ax.plot(rep.without_time_s, rep.without_m / 1e3, "--", color="tab:orange", lw=1.1,
                label="optimum without signals", zorder=4)
    ax.plot(t_path, s_path / 1e3, color="tab:blue", lw=1.6, label="filtered (signals passed on green)", zorder=5)
    stopped = [r for r in rep.signals if r.stopped]
    if stopped:
        ax.plot([r.passing_time_s for r in stopped], [r.position_m / 1e3 for r in stopped], "o", mfc="none",
                color="k", ms=7, label="halted at red, leaves at green", zorder=6)
    ax.plot(t_arr[g.stop_nodes[~g.route.signal_stop]], result.distance_m[g.stop_nodes[~g.route.signal_stop]] / 1e3,
            "v", color="k", ms=4, label="stops", zorder=6)
    label, with_, unit = headline_figure(result.summary(reference=False), result.vehicle)
    _, without, _ = headline_figure(rep.figures_without, result.vehicle)
    ax.set_title(f"{g.route.name}: {sig.n} signals (green bars), {len(stopped)} halts; {label} {with_:.2f} {unit} "
                 f"against {without:.2f} {unit} without signals")
    ax.set_xlabel("time on the timetable (s)")
    ax.set_ylabel("distance (km)")
    ax.set_xlim(0, t_end)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8, framealpha=0.95)
    fig.tight_layout()
    save_figure(fig, path)


__all__ = ["filter_figure", "fuel_figure", "mark_charges", "on_filtered_clock", "plot_filter", "plot_result", "plot_signals", "plot_sweep"]
