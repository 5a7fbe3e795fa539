"""``socp size SIZE.toml``: the battery and generator sizes that minimise the total cost
per 100 km over the file's routes, searched on the solves' sensitivities (two sizes: a
projected descent on a model of each size's energy saving; one size: cutting planes).

The file::

    routes = ["braunschweig", "example_line"]   # bundled cycles/lines, cycle CSVs, route TOMLs
    days = []                                    # day files (socp day), each one route
    weights = [1.0, 1.0]                         # optional, default equal
    ds = 10.0
    vehicle = "bus.toml"                         # optional base vehicle (or a [vehicle] table)
    [size]                                       # the sizes to choose: [lower, upper]
    battery_scale = [0.5, 4.0]
    generator_scale = [0.6, 1.5]
    [cost]
    battery_eur_per_kwh = 1500    # per kWh of battery_energy_max_kwh x battery_scale
    generator_eur_per_kw = 43     # per kW of egu_power_max_kw x generator_scale
    fuel_eur_per_l = 1.6          # diesel; hydrogen_eur_per_kg for a fuel cell
    electricity_eur_per_kwh = 0.25  # battery-electric and plug-in
    service_years = 5
    interest_rate = 0.05
    annual_km = 70000

Writes ``DIR/size.json`` (sizes, cost breakdown, each route's solve, the optimiser's
history) and ``DIR/size_cost.png`` (the total cost at every size the search evaluated; with
``--profiles`` along each size through the optimum, a few more solves per size). A day's
chargers (``days = ["day.toml"]``, ``charger_kw = [lower, upper]`` in ``[size]``,
``charger_eur_per_kw`` in ``[cost]``) are sized inside the day's solve, beside the battery. Exit status 0, or 1 on bad input or when no size within the bounds
drives every route.
"""

from __future__ import annotations

from pathlib import Path


def add_parser(subparsers):
    from .options import quiet_option

    p = subparsers.add_parser("size", help="choose battery and generator sizes for the least cost per 100 km",
                              description="Choose the battery and generator sizes that minimise the total cost "
                                          "per 100 km over the file's routes (searched on the solves' sensitivities).",
                              parents=[quiet_option()])
    p.add_argument("file", metavar="SIZE.toml", help="sizing file: routes, [size] bounds, [cost]")
    p.add_argument("--out", default="socp-out", metavar="DIR", help="output folder (default ./socp-out)")
    p.add_argument("--json", action="store_true", help="print size.json to stdout instead of the table")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes for the routes (default: every core, at most one per route; 0, or one "
                        "route solve at a time: this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="solve the routes on a Dask cluster: scheduler address, or 'local-cluster'")
    p.add_argument("--no-plot", action="store_true", help="no figure")
    p.add_argument("--profiles", action="store_true",
                   help="draw the total cost along each size through the optimum (a few more solves per size); "
                        "without it the figure shows the sizes the search evaluated, at no extra solve")
    p.set_defaults(func=run)
    return p


def size_text(result) -> str:
    """The chosen sizes, the cost breakdown, each route's solve, the search."""
    from ..apps.sizing import COMPONENTS

    d = result.to_dict()
    routes = ", ".join(r["route"] for r in d["routes"])
    lines = [f"Sizing a {d['vehicle_powertrain']} bus on {routes}, ds {result.problem.ds:g} m", ""]
    lines.append(f"{'size':<18}{'chosen':>9}   {'bounds':<12}size")
    for key, value in d["sizes"].items():
        lo, hi = d["bounds"][key]
        comp = d["components"][COMPONENTS[key][0]]
        amount = f"{comp['size_kwh']:.3g} kWh" if "size_kwh" in comp else f"{comp['size_kw']:.3g} kW"
        lines.append(f"{key:<18}{value:>9.3f}   {f'{lo:g} - {hi:g}':<12}{amount}")
    lines += ["", "Cost (EUR per 100 km)"]
    for key, value in d["cost"].items():
        lines.append(f"  {key.removesuffix('_cost_eur_per_100km'):<16}{value:>9.3f}")
    lines += ["", f"{'route':<22}{'weight':>7}  {'status':<9}{'fuel l/100 km':>14}{'energy EUR/100 km':>19}"]
    for r in d["routes"]:
        fuel = r.get("fuel_l_per_100km")
        lines.append(f"{r['route']:<22}{r['weight']:>7.2f}  {r['status']:<9}"
                     f"{'' if fuel is None else f'{fuel:.2f}':>14}{r['energy_cost_eur_per_100km']:>19.3f}")
    lines += ["", f"{d['method']}: {d['iterations']} iterations, {d['evaluations']} evaluations ({d['solves']} route "
                  f"solves, {d['scp_iterations']} SCP iterations): {d['optimiser_message']}",
              f"Every route at the chosen sizes converged and verified: {'yes' if d['ok'] else 'NO'}",
              f"Time: {d['wall_time_s']:.1f} s" + (f" (the figure's {d['profile_solves']} solves: "
                                                   f"{d['profile_time_s']:.1f} s more)" if d["profiles"] else "")]
    return "\n".join(lines)


def run(args) -> int:
    import gc
    import json
    from contextlib import ExitStack

    from ..io.figure_process import FigureProcess

    with ExitStack() as stack:
        figures = None
        if not args.no_plot:  # first: the figure's process imports matplotlib while this one imports the solver
            from ..apps.pool import cores

            figures = stack.enter_context(FigureProcess(spawn=cores() >= 2))
        from ..apps.sizing import PROFILE_POINTS, load_size_file, size
        from ..io.atomic import write_text
        from ..io.out_dir import SIZE_FILES, check_out_dir
        from ..io.provenance import file_record, produced_by, vehicle_file_values
        from ..io.size_plots import figure_data
        from .options import check_workers
        from .progress import Progress, wanted

        from ..errors import WorkerLost

        if args.own_process:  # what is imported lives to the end: the collections pass over it (0.1 s)
            gc.freeze()
        check_workers(args.workers)
        out = check_out_dir(args.out, writes="size")
        spec = load_size_file(args.file)
        with Progress(wanted(args), "socp size") as progress:
            try:
                result = size(**spec, workers=args.workers, scheduler=args.scheduler, progress=progress.say,
                              profile_points=PROFILE_POINTS if args.profiles and not args.no_plot else 0)
            except WorkerLost as exc:
                exc.args = (f"{exc}: --workers 0 runs the routes in this process",)
                raise
            progress.say("writing the files")
            written = [out / SIZE_FILES[0]]
            if figures is not None:  # drawn while size.json is written
                figures.draw("size_cost", figure_data(result), out / SIZE_FILES[1])
            record = result.to_dict()
            record.update(vehicle=vehicle_file_values(result.problem.vehicle),
                          produced_by=produced_by(args.argv, size_file=file_record(args.file)))
            text = json.dumps(record, indent=2)
            write_text(written[0], text + "\n")
            if figures is not None:
                written.append(figures.wait())
    if args.json:
        print(text)
    else:
        print(size_text(result))
        print("Wrote " + ", ".join(str(Path(p)) for p in written))
    return 0 if result.ok else 2
