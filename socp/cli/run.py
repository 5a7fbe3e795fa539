"""``socp run [ROUTE.toml]``: solve a route, print the table (or JSON), write the files."""

from __future__ import annotations

import sys
from pathlib import Path

from .options import (
    check_solve_numbers, eps_option, load_vehicle_option, provenance, quiet_option, solve_options, vehicle_option,
)


def add_parser(subparsers):
    p = subparsers.add_parser("run", help="solve a route (default: the built-in 28-stop bus line)",
                              parents=[solve_options(), eps_option(), vehicle_option(), quiet_option()])
    p.add_argument("route", nargs="?", help="route TOML file (default: built-in example line)")
    p.add_argument("--json", action="store_true", help="print the summary JSON to stdout instead of the table")
    p.add_argument("--no-plot", action="store_true", help="do not write the figure")
    p.set_defaults(func=run)
    return p


def _route_file(arg: str | None) -> Path:
    """The route file of ``socp run [ROUTE]``. A cycle is not one: its message names the
    command that makes a route of it."""
    from ..model import InputError, bundled_cycles, line_path

    if arg is None:
        return line_path("example_line")
    path = Path(arg)
    if not path.exists() and arg in bundled_cycles():
        raise InputError(f"{arg}: route file not found; '{arg}' is a bundled cycle: socp filter {arg} makes a route "
                         "of it and filters it")
    if path.suffix.lower() == ".csv" and path.is_file():
        raise InputError(f"{arg}: a CSV is not a route file (TOML); for a cycle, socp filter {arg} makes a route of it")
    return path


def run(args) -> int:
    from contextlib import ExitStack

    with ExitStack() as stack:
        figures = None
        if not args.no_plot:  # first: the figures' process imports matplotlib while this one imports the solver
            from ..io.figure_process import FigureProcess, a_core_is_free

            if a_core_is_free():
                figures = stack.enter_context(FigureProcess(kinds=("result", "signals")))
        return _run(args, figures)


def _run(args, figures) -> int:
    from ..model import load_route

    from ..apps.solve import solve
    from ..errors import InfeasibleError
    from ..io.out_dir import check_out_dir
    from ..io.outputs import write_outputs
    from ..io.provenance import file_record
    from ..io.report import signals_text, summary_json, summary_text, written_text
    from .messages import add_hints
    from .progress import Progress, wanted

    check_solve_numbers(args)
    out = check_out_dir(args.out)
    route_file = _route_file(args.route)
    route = load_route(route_file)
    vehicle = load_vehicle_option(args.vehicle)
    with Progress(wanted(args), "socp run") as progress:
        try:
            result = solve(route, vehicle, ds=args.ds, eps_mps=args.eps, max_iterations=args.max_iter,
                           progress=progress, summary_ahead=True)  # the summary below wants it all
        except InfeasibleError as exc:
            raise add_hints(exc, args.ds, route) from None
        progress.say("exact re-drive of the reference column")
        summary = result.summary()
        summary.update(provenance(args, vehicle, route=file_record(route_file, name=route.name),
                                  ds_m=args.ds, eps_mps=args.eps, max_iterations=args.max_iter))
        progress.say("writing the files")
        removed: list[Path] = []
        written = write_outputs(result, out, plot=not args.no_plot, summary=summary, removed=removed, cycle_format=args.cycle_format,
                                figure_process=figures)
    if args.json:
        print(summary_json(result, summary))
    else:
        print(summary_text(result))
        if result.signal_report is not None:
            print("\n" + signals_text(result))
        print("\n" + written_text(written, removed))
    if not result.ok:
        print(f"socp: result is {result.status}", file=sys.stderr)
        return 2
    return 0
