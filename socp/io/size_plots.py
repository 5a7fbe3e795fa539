"""The figure of ``socp size``: the total cost per 100 km at each size the search evaluated,
along each size through the optimum when asked (``--profiles``), and for a battery sized
with a day's chargers the trade-off between the two.

Built on a :class:`matplotlib.figure.Figure` and saved (pyplot never imported); matplotlib
is imported only when the figure is drawn. It is drawn from plain values
(:func:`figure_data`, JSON-able), so that ``socp size`` can draw it in a process of its own
while it solves (``figure_process``; on one core matplotlib's import runs on a thread
instead: ``preload``)."""

from __future__ import annotations

from pathlib import Path

from . import preload
from .atomic import save_figure

# size key -> (the vehicle file key of the size at scale 1 (None: the size is in its unit), its unit)
_AXES = {"battery_scale": ("battery_energy_max_kwh", "kWh"), "generator_scale": ("egu_power_max_kw", "kW"),
         "charger_kw": (None, "kW")}
_NO_COST = "cannot drive every route (no cost)"


def _mark_infeasible(ax, xs, label: bool) -> None:
    """Sizes without a cost: a dotted line across the panel and a cross on its bottom edge
    (x in data, y in axes fraction): a mark on the axis, never a point at some cost."""
    for i, x in enumerate(xs):
        ax.axvline(x, color="0.45", ls=":", lw=1.2, label=_NO_COST if label and i == 0 else None)
    if xs:
        ax.plot(xs, [0.0] * len(xs), "x", color="0.3", ms=9, mew=2, transform=ax.get_xaxis_transform(),
                clip_on=False)


def _size_panel(ax, data: dict, key: str) -> None:
    rows = data["profiles"].get(key)
    if rows:
        ok = [r for r in rows if r["feasible"]]
        ax.plot([r["value"] for r in ok], [r["total_cost_eur_per_100km"] for r in ok], "o-", color="tab:blue",
                label="total cost (the others at the optimum)")
        bad = [r["value"] for r in rows if not r["feasible"]]
        values = [r["value"] for r in rows]
    else:
        done = [p for p in data["history"] if key in p["sizes"]]
        ok = [p for p in done if p["feasible"]]
        ax.plot([p["sizes"][key] for p in ok], [p["total"] for p in ok], "o", color="tab:blue", alpha=0.7,
                label="total cost at each evaluation")
        bad = [p["sizes"][key] for p in done if not p["feasible"]]
        values = [p["sizes"][key] for p in done]
    chosen = data["sizes"][key]
    ax.plot([chosen], [data["total"]], "*", ms=15, color="tab:red", label=f"optimum {chosen:.3g}")
    _mark_infeasible(ax, bad, True)
    values = values + [chosen]
    pad = 0.04 * (max(values) - min(values) or 1.0)
    ax.set_xlim(min(values) - pad, max(values) + pad)
    size_key, unit = _AXES[key]
    ax.set_xlabel(f"{key} (1 = {data['base'][key]:g} {unit})" if size_key else
                  f"{key} ({unit}, chosen by the day's solve)")
    ax.set_ylabel("total cost (EUR per 100 km)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    others = ", ".join(f"{k} {v:.3g}" for k, v in data["sizes"].items() if k != key)
    ax.set_title((f"along {key}" if rows else f"{key}, as evaluated") + (f" ({others})" if others else ""),
                 fontsize=9)


def _trade_off_panel(ax, data: dict) -> None:
    """Battery against charger: every evaluation's pair coloured by its total cost (the
    charger the day's solve chose for that battery), sizes that cannot drive the day
    crossed at their battery on the axis, the optimum starred."""
    history = data["history"]
    ok = [p for p in history if p["feasible"] and "charger_kw" in p["sizes"]]
    if ok:
        dots = ax.scatter([p["sizes"]["battery_scale"] for p in ok], [p["sizes"]["charger_kw"] for p in ok],
                          c=[p["total"] for p in ok], cmap="viridis", s=40, zorder=3)
        ax.figure.colorbar(dots, ax=ax, label="total cost (EUR per 100 km)")
        chosen = sorted(ok, key=lambda p: p["sizes"]["battery_scale"])
        ax.plot([p["sizes"]["battery_scale"] for p in chosen], [p["sizes"]["charger_kw"] for p in chosen], "-",
                color="0.6", lw=1, zorder=2, label="cheapest charger for each battery")
    _mark_infeasible(ax, [p["sizes"]["battery_scale"] for p in history if not p["feasible"]], True)
    ax.plot([data["sizes"]["battery_scale"]], [data["sizes"]["charger_kw"]], "*", ms=15, color="tab:red", zorder=4,
            label="optimum")
    lo, hi = data["charger_bounds"]
    ax.axhspan(lo, hi, color="tab:green", alpha=0.06, label=f"charger bounds {lo:g}-{hi:g} kW")
    ax.set_xlabel("battery_scale")
    ax.set_ylabel("charger_kw (kW)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("battery against charger", fontsize=9)


def figure_data(result) -> dict:
    """What the figure shows of a sizing's result (``SizeResult``), as JSON-able values (the
    figure may be drawn in another process: ``figure_process``)."""
    history = getattr(result, "history", None) or []
    base = result.problem.vehicle.file_keys()
    bounds = getattr(result.problem, "bounds", {})
    return {"sizes": dict(result.sizes), "total": result.best.total, "cost": dict(result.best.cost),
            "profiles": result.profiles,
            "history": [{"sizes": dict(p.sizes), "feasible": p.feasible, "total": p.total if p.feasible else None}
                        for p in history],
            "base": {k: base[size_key] for k, (size_key, _) in _AXES.items() if size_key and k in result.sizes},
            "charger_bounds": list(bounds["charger_kw"]) if "charger_kw" in bounds else None}


def draw_size_cost(data: dict):
    """The figure of :func:`figure_data`'s values (:func:`size_cost_figure`)."""
    preload.wait()
    from matplotlib.figure import Figure

    trade = "charger_kw" in data["sizes"] and "battery_scale" in data["sizes"]
    keys = [k for k in data["sizes"] if not (trade and k == "charger_kw")]  # the charger: in the trade-off
    n = max(1, len(keys) + trade)
    fig = Figure(figsize=(5.2 * n, 4.3))
    axes = fig.subplots(1, n, squeeze=False)[0]
    for ax, key in zip(axes, keys):
        _size_panel(ax, data, key)
    if trade:
        _trade_off_panel(axes[-1], data)
    cost = data["cost"]
    parts = ", ".join(f"{k.removesuffix('_cost_eur_per_100km')} {v:.2f}" for k, v in cost.items()
                      if k != "total_cost_eur_per_100km")
    fig.suptitle(f"Sizing: {cost['total_cost_eur_per_100km']:.2f} EUR per 100 km at the optimum ({parts})",
                 fontsize=10)
    fig.tight_layout()
    return fig


def size_cost_figure(result):
    """One panel per size: the total cost at the profile points (``result.profiles``, solved
    with the other sizes at the optimum) where they were asked for, else at every size the
    search evaluated; the optimum starred. A size that cannot drive every route has no cost:
    it is a dotted line across the panel and a cross on its bottom edge, never a point at
    some cost. A battery sized with a day's chargers adds their trade-off."""
    return draw_size_cost(figure_data(result))


# a figure like a two-size sizing's, drawn once to load the fonts before the real one
_WARM_UP = {"sizes": {"battery_scale": 2.0, "generator_scale": 0.6}, "total": 21.0,
            "cost": {"total_cost_eur_per_100km": 21.0, "energy_cost_eur_per_100km": 18.0,
                     "battery_cost_eur_per_100km": 2.0, "generator_cost_eur_per_100km": 1.0},
            "profiles": {}, "history": [{"sizes": {"battery_scale": 1.0, "generator_scale": 1.0}, "feasible": True,
                                         "total": 27.0}],
            "base": {"battery_scale": 5.0, "generator_scale": 160.0}, "charger_bounds": None}


def warm_up() -> None:
    """matplotlib imported and one figure drawn (into memory): what the first figure of a
    process spends on its fonts is spent here (``figure_process``, before the data come)."""
    import io

    draw_size_cost(_WARM_UP).savefig(io.BytesIO(), format="png")


def plot_size_cost(result, path: str | Path) -> Path:
    """``size_cost.png``: :func:`size_cost_figure`, saved."""
    save_figure(size_cost_figure(result), path)
    return Path(path)


__all__ = ["draw_size_cost", "figure_data", "plot_size_cost", "size_cost_figure", "warm_up"]
