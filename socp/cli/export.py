"""``socp export [ROUTE] [--vehicle FILE] [--ds M] --out DIR``: the SCP's convex problems as
CBF benchmark instances (:func:`socp.apps.export.export_problems`), with ``index.json``.

Prints one line per problem (file, iteration, size, the objective Clarabel reached on it)
and the files written. Exit code 0 when the SCP converged and its optimum passed the exact
re-check, 2 otherwise (the problems are written either way)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..defaults import DEFAULT_DS_M
from .options import eps_option, load_vehicle_option, provenance, quiet_option, vehicle_option


def add_parser(subparsers):
    p = subparsers.add_parser(
        "export", help="write the SCP's convex problems as CBF benchmark files (default: the built-in line)",
        description="Solve a route as socp run does and write each SCP iteration's convex problem, and the exact "
                    "re-drive's, as a CBF file (Conic Benchmark Format: cones F, L=, L+, Q, QR), with index.json "
                    "(file, iteration, objective Clarabel reached, n, m, nnz).",
        parents=[eps_option(), vehicle_option(), quiet_option()])
    p.add_argument("route", nargs="?",
                   help="route TOML file or bundled line (example_line, dp_line; default: the built-in example line)")
    p.add_argument("--ds", type=float, default=DEFAULT_DS_M, help=f"node spacing in metres (default {DEFAULT_DS_M:g})")
    p.add_argument("--out", required=True, help="output folder for the CBF files and index.json")
    p.add_argument("--max-iter", type=int, default=20, help="maximum SCP iterations (default 20)")
    p.set_defaults(func=run)
    return p


def _route_file(name: str | None) -> Path:
    from ..model import bundled_lines, line_path

    if name is None:
        return line_path("example_line")
    if not Path(name).exists() and name in bundled_lines():
        return line_path(name)
    return Path(name)


def run(args) -> int:
    from ..model import load_route

    from ..apps.export import INDEX, check_export_dir, export_problems
    from ..errors import InfeasibleError
    from ..io.provenance import file_record
    from .messages import add_hints
    from .options import check_solve_numbers
    from .progress import Progress, wanted

    check_solve_numbers(args)
    out = check_export_dir(args.out)
    route_file = _route_file(args.route)
    route = load_route(route_file)
    vehicle = load_vehicle_option(args.vehicle)
    made = provenance(args, vehicle, route=file_record(route_file, name=route.name), ds_m=args.ds,
                      eps_mps=args.eps, max_iterations=args.max_iter)
    with Progress(wanted(args), "socp export") as progress:
        try:
            done = export_problems(route, vehicle, args.ds, out, eps_mps=args.eps, max_iterations=args.max_iter,
                                   progress=progress, produced_by=made)
        except InfeasibleError as exc:
            raise add_hints(exc, args.ds, route) from None
    print(f"Route '{route.name}': {done.nodes} nodes (ds {args.ds:g} m); SCP {done.status}, "
          f"{sum(p.kind == 'scp' for p in done.problems)} iterations")
    print()
    print(f"{'file':<19} {'iteration':>9} {'n':>7} {'m':>8} {'nnz':>8}  {'objective kJ':>17}  {'Clarabel its':>12}  {'s':>6}")
    for p in done.problems:
        objective = f"{p.objective:17.9f}" if p.objective is not None else f"{p.status:>17}"
        it = str(p.iteration) if p.iteration is not None else "re-drive"
        print(f"{p.file:<19} {it:>9} {p.n:>7} {p.m:>8} {p.nnz:>8}  {objective}  {p.clarabel_iterations:>12}  "
              f"{p.clarabel_solve_s:6.2f}")
    print()
    print(f"Wrote {len(done.problems)} CBF files and {INDEX} into {out} ({done.wall_time_s:.1f} s)")
    if done.status != "optimal":
        print(f"socp: result is {done.status}", file=sys.stderr)
        return 2
    return 0
