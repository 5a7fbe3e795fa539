"""``powertrains.png`` of a sweep over vehicle files: for each route, every vehicle's energy
per km and (with the sweep's prices) its energy cost per 100 km side by side, so that
powertrains compare on the energy each turns into motion and on what it costs. Cases that
are not optimal are left out and counted."""

from __future__ import annotations

from pathlib import Path

from .atomic import save_figure

COLUMNS = (("energy_kwh_per_km", "energy (kWh per km)"), ("energy_cost_eur_per_100km", "energy cost (EUR per 100 km)"))


def powertrain_figure(rows: list[dict], key: str = "vehicle"):
    """One panel per figure column present, bars per vehicle file grouped by route."""
    import numpy as np
    from matplotlib.figure import Figure

    ok = [r for r in rows if r.get("status") == "optimal"]
    columns = [(c, label) for c, label in COLUMNS if any(r.get(c) is not None for r in ok)]
    vehicles = list(dict.fromkeys(r[key] for r in rows))
    routes = list(dict.fromkeys(r["route"] for r in rows))
    fig = Figure(figsize=(max(5.2, 1.6 * len(vehicles) * len(routes)) * len(columns) or 5.2, 4.4))
    axes = fig.subplots(1, max(1, len(columns)), squeeze=False)[0]
    width = 0.8 / max(1, len(vehicles))
    for ax, (column, label) in zip(axes, columns):
        for i, veh in enumerate(vehicles):
            values = [next((r[column] for r in ok if r["route"] == route and r[key] == veh
                            and r.get(column) is not None), np.nan) for route in routes]
            power = next((r.get("powertrain") for r in rows if r[key] == veh and r.get("powertrain")), "")
            ax.bar(np.arange(len(routes)) + (i - (len(vehicles) - 1) / 2) * width, values, width,
                   label=f"{Path(str(veh)).stem} ({power})" if power else Path(str(veh)).stem, color=f"C{i % 10}")
        ax.set_xticks(range(len(routes)), routes)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=7)
    failed = len(rows) - len(ok)
    fig.suptitle(f"Powertrains compared: {len(ok)} optimal cases" + (f", {failed} not optimal (not drawn)"
                                                                   if failed else ""), fontsize=10)
    fig.tight_layout()
    return fig


def plot_powertrains(rows: list[dict], out_dir: str | Path) -> Path:
    path = Path(out_dir) / "powertrains.png"
    save_figure(powertrain_figure(rows), path)
    return path


__all__ = ["plot_powertrains", "powertrain_figure"]
