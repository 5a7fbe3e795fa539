"""A sweep's figures: ``fuel.png`` (fuel against each swept parameter) and, for two,
``fuel_heatmap.png``. Apart from a run's figures (``plots.py``) so that drawing them loads
matplotlib and nothing of the solver (a sweep's own process never solves)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .atomic import save_figure
from .tables import as_records

PLOT_METRIC = ("fuel_l_per_100km", "fuel (l/100 km)")

def _swept_parameters(rows: list[dict], keys: list[str]) -> list[str]:
    return [k for k in keys if len({r.get(k) for r in rows}) > 1]


def fuel_figure(table, param_keys: list[str]):
    """The figure of ``fuel.png``: fuel against each swept parameter, one line per route
    (mean over the other parameters, band from their minimum to maximum); None when no
    parameter varies. Only optimal cases are plotted; the others are counted."""
    from matplotlib.figure import Figure

    rows = as_records(table)
    metric, label = PLOT_METRIC
    swept = _swept_parameters(rows, param_keys)
    if not swept:
        return None
    routes = list(dict.fromkeys(r["route"] for r in rows))
    ok = [r for r in rows if r.get("status") == "optimal" and r.get(metric) is not None]
    failed = len(rows) - len(ok)
    n = len(swept)
    others = n > 1
    ncols = min(n, 3)
    nrows = -(-n // ncols)
    fig = Figure(figsize=(5.2 * ncols, 3.9 * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False)
    for ax, key in zip(axes.flat, swept):
        xs = sorted({r[key] for r in rows})
        for i, route in enumerate(routes):
            color = f"C{i % 10}"
            y = []
            for x in xs:
                vals = [r[metric] for r in ok if r["route"] == route and r[key] == x]
                y.append((np.mean(vals), min(vals), max(vals)) if vals else (np.nan,) * 3)
            y = np.array(y)
            ax.plot(xs, y[:, 0], "o-", color=color, label=route)
            if others:
                ax.fill_between(xs, y[:, 1], y[:, 2], color=color, alpha=0.15, lw=0)
        ax.set_xlabel(key)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.set_title(f"fuel against {key}", fontsize=9)  # what the band is, once above: a panel is too narrow
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(f"Sweep: {len(rows)} cases, {len(ok)} optimal" + (f", {failed} not optimal (not plotted)" if failed else "")
                 + ("\nline: mean over the other swept parameters; band: their minimum to maximum" if others else ""),
                 fontsize=10)
    fig.tight_layout()
    return fig


def plot_sweep(table, param_keys: list[str], out_dir: str | Path) -> list[Path]:
    """``fuel.png`` (:func:`fuel_figure`) and, for two swept parameters, ``fuel_heatmap.png``;
    with vehicle files swept, ``powertrains.png`` (``powertrain_plots.py``). Only optimal,
    verified cases are plotted; the others are counted."""
    import matplotlib
    from matplotlib.figure import Figure

    rows = as_records(table)
    metric, label = PLOT_METRIC
    written: list[Path] = []
    if "vehicle" in _swept_parameters(rows, param_keys):  # vehicle files: powertrains compared
        from .powertrain_plots import plot_powertrains

        written.append(plot_powertrains(rows, out_dir))
        param_keys = [k for k in param_keys if k != "vehicle"]
    swept = _swept_parameters(rows, param_keys)
    routes = list(dict.fromkeys(r["route"] for r in rows))
    ok_ids = {id(r) for r in rows if r.get("status") == "optimal" and r.get(metric) is not None}
    fig = fuel_figure(rows, param_keys)
    if fig is None:
        return written
    out_dir = Path(out_dir)
    n = len(swept)
    path = out_dir / "fuel.png"
    save_figure(fig, path)
    written.append(path)

    if n == 2:
        kx, ky = swept
        xs, ys = sorted({r[kx] for r in rows}), sorted({r[ky] for r in rows})
        fig = Figure(figsize=(5.6 * len(routes), 4.4))
        axes = fig.subplots(1, len(routes), squeeze=False)
        for ax, route in zip(axes.flat, routes):
            z = np.full((len(ys), len(xs)), np.nan)
            status = {}
            for r in rows:
                if r["route"] != route:
                    continue
                j, i = ys.index(r[ky]), xs.index(r[kx])
                if id(r) in ok_ids:
                    z[j, i] = r[metric]
                else:
                    status[(j, i)] = r.get("status") or "failed"
            cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.85")
            im = ax.imshow(np.ma.masked_invalid(z), origin="lower", cmap=cmap, aspect="auto")
            for j in range(len(ys)):
                for i in range(len(xs)):
                    if np.isfinite(z[j, i]):
                        text, color = f"{z[j, i]:.2f}", "k" if im.norm(z[j, i]) > 0.6 else "w"
                    else:
                        text, color = status.get((j, i), "-"), "0.2"
                    ax.text(i, j, text, ha="center", va="center", fontsize=7, color=color)
            ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
            ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
            ax.set_xlabel(kx)
            ax.set_ylabel(ky)
            ax.set_title(route, fontsize=10)
            fig.colorbar(im, ax=ax, label=label)
        fig.tight_layout()
        path = out_dir / "fuel_heatmap.png"
        save_figure(fig, path)
        written.append(path)
    return written


__all__ = ["PLOT_METRIC", "fuel_figure", "plot_sweep"]
