"""A figure like the paper's Fig. 3: speed over distance (v_max shaded, reference
dash-dotted, optimum solid), then battery energy and the power split."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..model.vehicle import KWH_J

from ..core.result import Result


def save_figure(fig, path, dpi: int = 110) -> None:
    """Write ``fig`` as PNG atomically (temporary file, then rename) and close it."""
    import matplotlib.pyplot as plt

    from .report import atomic_path

    path = Path(path)
    fd, tmp = atomic_path(path, suffix=".png")
    try:
        with os.fdopen(fd, "wb") as f:
            fig.savefig(f, format="png", dpi=dpi)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)


def plot_result(result: Result, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s_km = result.distance_m / 1e3
    g = result.grid
    fig, axes = plt.subplots(3, 1, figsize=(12, 8.5), sharex=True, gridspec_kw={"height_ratios": [2.2, 1, 1.3]})
    ax = axes[0]
    vmax = np.where(g.is_stop, np.nan, g.v_max_mps * 3.6)
    ax.fill_between(s_km, 0, vmax, step=None, color="0.88", label="speed limit $v_{max}$")
    ax.plot(s_km, result.reference.v_mps * 3.6, "-.", color="tab:gray", lw=1.2, label="initial reference")
    ax.plot(s_km, result.speed_mps * 3.6, "-", color="tab:blue", lw=1.6, label="optimum (filtered)")
    ax.plot(s_km[g.stop_nodes], np.zeros(g.stop_nodes.size), "v", color="k", ms=5, label="stops")
    ax.set_ylabel("speed (km/h)")
    ax.set_ylim(0, np.nanmax(vmax) * 1.08)
    summary = result.summary()
    ref_fuel = summary["reference"].get("fuel_mj")
    title = f"{g.route.name}: fuel {summary.get('fuel_mj', float('nan')):.1f} MJ"
    if ref_fuel:
        title += f" (reference {ref_fuel:.1f} MJ)"
    title += f", {summary['iterations']} SCP iterations, " + ("verified" if result.verified else "NOT verified")
    ax.set_title(title)
    ax.legend(loc="upper right", ncol=4, fontsize=8)
    ev = result.optimum
    if ev.drivable:
        axes[1].plot(s_km, ev.battery_j / KWH_J, color="tab:green")
        axes[1].axhline(result.vehicle.battery_energy_min_j / KWH_J, color="k", ls=":", lw=0.8)
        axes[1].axhline(result.vehicle.battery_energy_max_j / KWH_J, color="k", ls=":", lw=0.8)
        s_mid = 0.5 * (s_km[:-1] + s_km[1:])
        dt = 2 * g.ds_m / (ev.v_mps[:-1] + ev.v_mps[1:])
        for force, label, color in ((ev.f_g_n, "EGU", "tab:red"), (ev.f_b_n, "battery", "tab:green"),
                                    (ev.f_m_n, "EM (wheel)", "tab:blue"), (ev.f_m_n - ev.f_t_n, "brakes", "k")):
            sign = -1 if label == "brakes" else 1
            axes[2].plot(s_mid, sign * force * g.ds_m / dt / 1e3, lw=0.9, label=label, color=color)
        axes[2].legend(loc="upper right", ncol=4, fontsize=8)
    axes[1].set_ylabel("battery (kWh)")
    axes[2].set_ylabel("mean power (kW)")
    axes[2].set_xlabel("distance (km)")
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)


def plot_filter(fr, path: Path) -> None:
    """Original vs filtered speed over time and over distance, with the stops."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cr, res = fr.cycle_route, fr.result
    fig, (ax_t, ax_s) = plt.subplots(2, 1, figsize=(12, 7.5))
    for i, c in enumerate(cr.cycles):
        label = "original" if len(cr.cycles) == 1 else ("runs" if i == 0 else None)
        ax_t.plot(c.time_s - c.time_s[0], c.speed_mps * 3.6, color="tab:gray", lw=0.9, alpha=0.8 if len(cr.cycles) == 1 else 0.4, label=label)
    ax_t.plot(fr.filtered.time_s, fr.filtered.speed_mps * 3.6, color="tab:blue", lw=1.3, label="filtered")
    arr = fr.filtered_arrivals_s()
    ax_t.plot(arr, np.zeros_like(arr), "v", color="k", ms=5, label="stops (filtered arrival)")
    s_orig = fr.summary()
    ax_t.set_title(
        f"{res.grid.route.name}: original not followable at {s_orig['original_unfollowable_samples']} samples, "
        f"filtered at {s_orig['filtered_unfollowable_samples']}; fuel {s_orig.get('fuel_mj', float('nan')):.1f} MJ, "
        + ("verified" if res.verified else "NOT verified"))
    ax_t.set_xlabel("time (s)")
    ax_t.set_ylabel("speed (km/h)")
    ax_t.legend(loc="upper right", fontsize=8, ncol=3)
    s_km = res.distance_m / 1e3
    g = res.grid
    ax_s.fill_between(s_km, 0, np.where(g.is_stop, np.nan, g.v_max_mps * 3.6), color="0.9", label="speed limit (envelope + margin)")
    ax_s.plot(cr.reference_s_m / 1e3, cr.reference_v_mps * 3.6, "-.", color="tab:gray", lw=1.0, label="original (mean of runs)" if len(cr.cycles) > 1 else "original")
    ax_s.plot(s_km, res.speed_mps * 3.6, color="tab:blue", lw=1.3, label="filtered")
    ax_s.plot(s_km[g.stop_nodes], np.zeros(g.stop_nodes.size), "v", color="k", ms=5, label="stops")
    ax_s.set_xlabel("distance (km)")
    ax_s.set_ylabel("speed (km/h)")
    ax_s.legend(loc="upper right", fontsize=8, ncol=4)
    for a in (ax_t, ax_s):
        a.grid(alpha=0.3)
        a.set_ylim(bottom=0)
    fig.tight_layout()
    save_figure(fig, path)
