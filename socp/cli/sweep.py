"""``socp sweep SWEEP.toml --out DIR``: a component-sizing sweep from a TOML file.

The file::

    routes = ["braunschweig", "lines/example.toml"]   # bundled cycles/lines, cycle CSVs, route TOMLs
    ds = 10.0                                          # node spacing, m (default 10)
    vehicle = "bus.toml"                               # optional base vehicle (or a [vehicle] table)
    scheduler = "local-cluster"                        # optional: Dask (or an address)
    workers = 2                                        # optional: processes (default: every core)

    [grid]                                             # crossed; keys of the vehicle file
    battery_energy_max_kwh = [0.6, 1.2, 2.4]
    egu_power_max_kw = [140, 160, 180]

(``[[cases]]`` tables instead of ``[grid]`` give an explicit list; ``eps_mps`` and
``max_iterations`` set the SCP stopping rule.) Relative paths resolve against the TOML
file's folder. Writes ``DIR/results.csv`` (a row appended as each case finishes; run the
same command again to resume), ``DIR/results.parquet`` (with pyarrow), ``DIR/fuel.png``
(fuel against each swept parameter, one line per route) and, for two swept parameters,
``DIR/fuel_heatmap.png``. Exit status: 0 when every case is optimal and verified, 2 when
some case is not (its row says why), 1 on bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..io.plots import save_figure

SWEEP_FILE_KEYS = ("routes", "ds", "vehicle", "grid", "cases", "scheduler", "workers", "eps_mps", "max_iterations")
PLOT_METRIC = ("fuel_l_per_100km", "fuel (l/100 km)")


def load_sweep_file(path: str | Path) -> dict:
    """Read and check a sweep TOML; returns keyword arguments for :func:`socp.sweep.sweep`."""
    from ..model import InputError, vehicle_from_mapping
    from ..model._toml import check_keys, read_toml

    path = Path(path)
    data = read_toml(path, "sweep")
    check_keys(data, SWEEP_FILE_KEYS, str(path))
    base = path.resolve().parent
    if "routes" not in data:
        raise InputError(f"{path}: 'routes' is missing (bundled cycle names, cycle CSV or route TOML paths)")
    routes = data["routes"]
    if isinstance(routes, str):
        routes = [routes]
    if not isinstance(routes, list) or not routes or not all(isinstance(r, str) for r in routes):
        raise InputError(f"{path}: 'routes' must be a non-empty list of strings, got {data['routes']!r}")
    if "grid" in data and "cases" in data:
        raise InputError(f"{path}: give either [grid] or [[cases]], not both")
    params = data.get("grid", data.get("cases"))
    if "grid" in data and not isinstance(params, dict):
        raise InputError(f"{path}: [grid] must be a table of key = [values]")
    if "cases" in data and not isinstance(params, list):
        raise InputError(f"{path}: cases must be an array of tables ([[cases]])")
    out = {"params": params, "routes": routes, "base_dir": base}
    if "ds" in data:
        out["ds"] = data["ds"]
    vehicle = data.get("vehicle")
    if isinstance(vehicle, str):
        vpath = Path(vehicle).expanduser()
        out["vehicle"] = vpath if vpath.is_absolute() else base / vpath
    elif isinstance(vehicle, dict):
        out["vehicle"] = vehicle_from_mapping(vehicle, where=f"{path} [vehicle]")
    elif vehicle is not None:
        raise InputError(f"{path}: vehicle must be a file name or a [vehicle] table, got {vehicle!r}")
    if "scheduler" in data:
        if not isinstance(data["scheduler"], str):
            raise InputError(f"{path}: scheduler must be an address or \"local-cluster\", got {data['scheduler']!r}")
        out["scheduler"] = data["scheduler"]
    if "workers" in data:
        out["workers"] = data["workers"]
    if "eps_mps" in data:
        out["eps_mps"] = data["eps_mps"]
    if "max_iterations" in data:
        out["max_iterations"] = data["max_iterations"]
    return out


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("sweep", help="component-sizing sweep: vehicle parameter grid x routes, resumable",
                              description=__doc__.split("\n\n")[0])
    p.add_argument("file", metavar="SWEEP.toml", help="sweep file: routes, ds, optional vehicle, [grid]")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output folder; results.csv grows as cases finish, the same --out resumes")
    p.add_argument("--workers", type=int, metavar="N", help="worker processes (default: every core; 0: this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on a Dask cluster: scheduler address, or 'local-cluster' to start one here")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no report")
    p.set_defaults(handler=run)
    return p


# ---------------------------------------------------------------------------- figures

def _rows(table) -> list[dict]:
    if hasattr(table, "to_dict"):
        return [{k: (None if _isnan(v) else v) for k, v in r.items()} for r in table.to_dict("records")]
    return list(table)


def _isnan(v) -> bool:
    try:
        return v is None or v != v
    except Exception:  # noqa: BLE001 - e.g. pandas.NA
        return True


def swept_parameters(rows: list[dict], keys: list[str]) -> list[str]:
    return [k for k in keys if len({r.get(k) for r in rows}) > 1]


def plot_sweep(table, param_keys: list[str], out_dir: str | Path) -> list[Path]:
    """``fuel.png``: fuel against each swept parameter, one line per route (mean over the
    other parameters, band from their minimum to maximum); ``fuel_heatmap.png`` for two
    swept parameters. Only optimal, verified cases are plotted; the others are counted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    rows = _rows(table)
    metric, label = PLOT_METRIC
    swept = swept_parameters(rows, param_keys)
    routes = list(dict.fromkeys(r["route"] for r in rows))
    ok = [r for r in rows if r.get("status") == "optimal" and r.get(metric) is not None]
    ok_ids = {id(r) for r in ok}
    failed = len(rows) - len(ok)
    written: list[Path] = []
    if not swept:
        return written
    out_dir = Path(out_dir)

    n = len(swept)
    ncols = min(n, 3)
    nrows = -(-n // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.2 * ncols, 3.9 * nrows), squeeze=False)
    for ax, key in zip(axes.flat, swept):
        xs = sorted({r[key] for r in rows})
        others = len(swept) > 1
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
        ax.set_title(f"fuel against {key}" + (" (mean; band: min-max over the others)" if others else ""),
                     fontsize=9)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(f"Sweep: {len(rows)} cases, {len(ok)} optimal" + (f", {failed} not optimal (not plotted)" if failed else ""),
                 fontsize=10)
    fig.tight_layout()
    path = out_dir / "fuel.png"
    save_figure(fig, path)
    plt.close(fig)
    written.append(path)

    if n == 2:
        kx, ky = swept
        xs, ys = sorted({r[kx] for r in rows}), sorted({r[ky] for r in rows})
        fig, axes = plt.subplots(1, len(routes), figsize=(5.6 * len(routes), 4.4), squeeze=False)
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
        plt.close(fig)
        written.append(path)
    return written


# ---------------------------------------------------------------------------- command

def run(args) -> int:
    from ..model import InputError

    from ..errors import SocpError
    from ..apps.sweep import RESULTS_CSV, RESULTS_PARQUET, expand_cases, sweep

    import signal

    def terminate(signum, frame):
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, terminate)  # clean up the workers on SIGTERM too
    except ValueError:  # not the main thread
        previous = None
    out = Path(args.out)
    try:
        spec = load_sweep_file(args.file)
        if args.workers is not None:
            spec["workers"] = args.workers
        if args.scheduler is not None:
            spec["scheduler"] = args.scheduler
        param_keys = list(dict.fromkeys(k for c in expand_cases(spec["params"]) for k in c))
        table = sweep(**spec, out=out, progress=not args.quiet)
        written = [out / RESULTS_CSV] + ([out / RESULTS_PARQUET] if (out / RESULTS_PARQUET).exists() else [])
        written += plot_sweep(table, param_keys, out)
    except (InputError, SocpError) as exc:
        print(f"socp: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"socp: interrupted; finished cases are in {out / RESULTS_CSV}; run the same command to resume",
              file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    rows = _rows(table)
    bad = [r for r in rows if r.get("status") != "optimal"]
    if not args.quiet:
        counts: dict[str, int] = {}
        for r in bad:
            counts[r["status"]] = counts.get(r["status"], 0) + 1
        detail = ", ".join(f"{v} {k}" for k, v in counts.items())
        print(f"{len(rows)} cases: {len(rows) - len(bad)} optimal" + (f", {detail}" if bad else ""))
        print("Wrote " + ", ".join(str(p) for p in written))
    return 2 if bad else 0


def main(argv: list[str] | None = None) -> int:
    """``python -m socp.cli_sweep sweep SWEEP.toml --out DIR`` (the same as ``socp sweep``)."""
    parser = argparse.ArgumentParser(prog="socp")
    sub = parser.add_subparsers(dest="command", required=True)
    add_parser(sub)
    args = parser.parse_args(argv)
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
