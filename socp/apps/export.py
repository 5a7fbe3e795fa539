"""The SCP's convex problems as benchmark instances (``socp export``).

Every convex problem one SCP run solves, and the exact re-drive's (the power split along the
optimum's speed, ``assemble/fixed_speed.py``), is written as a CBF file (``socp/io/cbf.py``)
with an ``index.json`` listing them. Each problem is the full one of its iteration (every
row: the SCP's row screening is a way of solving it, not part of it), captured when the SCP
reports the iteration through its ``progress`` callback, when the problem object still holds
the values of that solve. Each is then solved once more by Clarabel, with its default
settings, and ``objective`` in the index is what Clarabel reached on exactly that problem
(kJ, the file's units, its constant included).
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..assemble import ConicProblem, build_fixed_speed_problem
from ..assemble.scp_problem import proximal_constant_kj
from ..core.conic import ConicSolver
from ..core.continuation import coarse_start, wants_continuation
from ..core.reference import initial_reference
from ..core.scp import DEFAULT_EPS_MPS, DEFAULT_MAX_ITERATIONS, ScpSolver
from ..defaults import DEFAULT_DS_M
from ..io.atomic import write_text
from ..io.cbf import CbfProblem, from_clarabel, write_cbf
from ..model import InputError, Route, Vehicle, make_grid

INDEX = "index.json"
INDEX_FORMAT = "socp-export-1"
# Clarabel's own defaults for the reference objective (the SCP runs without equilibration
# and iterative refinement, conic.FAST_SETTINGS): what a solver developer compares against
REFERENCE_SETTINGS = {"equilibrate_enable": True, "iterative_refinement_enable": True}


@dataclass
class ExportedProblem:
    file: str
    iteration: int | None  # SCP iteration; None for the exact re-drive
    kind: str  # "scp" or "exact re-drive"
    objective: float | None  # kJ: Clarabel on exactly this problem, the constant included (None: unsolved)
    status: str
    n: int  # CBF variables (the epigraph's included)
    m: int  # CBF constraint rows
    nnz: int  # nonzeros of the CBF constraint matrix (ACOORD)
    cones: dict = field(default_factory=dict)  # CBF cone kind -> number of cones
    clarabel_iterations: int = 0
    clarabel_solve_s: float = 0.0
    scp_objective: float | None = None  # kJ: the SCP's own solve (screened rows, loose tolerances early)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass
class Export:
    out_dir: Path
    problems: list[ExportedProblem]
    nodes: int
    ds_m: float
    converged: bool
    status: str
    wall_time_s: float
    index: dict = field(repr=False, default_factory=dict)


def _snapshot(problem: ConicProblem, constant_kj: float) -> ConicProblem:
    """A copy of the values the problem holds now (the SCP rewrites them in place)."""
    return dataclasses.replace(problem, P=problem.P.copy(), q=problem.q.copy(), A=problem.A.copy(),
                               b=problem.b.copy(), constant_kj=constant_kj, update=None, screenable=None)


def _cbf(problem: ConicProblem, comment: str) -> CbfProblem:
    return from_clarabel(problem.P, problem.q, problem.A, problem.b, problem.n_zero, problem.n_nonneg,
                         problem.n_soc, constant=problem.constant_kj, comment=comment)


def _earlier_files(out_dir: Path) -> list[Path]:
    """The CBF files an earlier export listed in this folder's index.json (to be replaced)."""
    try:
        index = json.loads((out_dir / INDEX).read_text())
    except (OSError, ValueError):
        return []
    if not isinstance(index, dict) or index.get("format") != INDEX_FORMAT:
        return []
    return [out_dir / p["file"] for p in index.get("problems", []) if isinstance(p, dict)
            and isinstance(p.get("file"), str) and Path(p["file"]).name == p["file"] and p["file"].endswith(".cbf")]


def check_export_dir(out_dir: str | Path) -> Path:
    """A folder for an export: not a file, and not one that holds files of socp's other
    commands (a run's, a sweep's, a sizing's) or an index.json that is not an export's."""
    from ..io.out_dir import check_out_dir, families

    path = check_out_dir(out_dir, "run")
    if path.is_dir():
        taken = [name for name in families()["run"][1] if (path / name).exists()]
        if taken:
            raise InputError(f"output folder '{path}' holds the files of a socp run ({', '.join(taken)}); "
                             "use another folder")
        index = path / INDEX
        if index.exists() and _format(index) != INDEX_FORMAT:
            raise InputError(f"output folder '{path}' holds an index.json that socp export did not write; "
                             "use another folder")
    return path


def _format(path: Path):
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data.get("format") if isinstance(data, dict) else None


def export_problems(route: Route, vehicle: Vehicle | None = None, ds: float = DEFAULT_DS_M, out_dir: str | Path = "socp-export",
                    *, eps_mps: float = DEFAULT_EPS_MPS, max_iterations: int = DEFAULT_MAX_ITERATIONS,
                    progress=None, produced_by: dict | None = None) -> Export:
    """Run the SCP on ``route`` as ``socp run`` does (a fine grid from a coarser grid's
    optimum, section 5 of docs/method.md) and write each iteration's convex problem, and the
    exact re-drive's, as CBF files with ``index.json`` into ``out_dir``. The coarse levels'
    problems (another grid) are not written. Returns what was written."""
    begin = time.perf_counter()
    vehicle = vehicle or Vehicle()
    if route.signals is not None:
        raise InputError(f"route '{route.name}': socp export does not choose green windows for traffic signals "
                         "(its problems would be one trial of many); give the route without them")
    out = Path(out_dir)
    grid = make_grid(route, ds)
    start = None
    if wants_continuation(grid):
        start = coarse_start(vehicle, grid, eps_mps, max_iterations, {}, progress)
    scp = ScpSolver(grid, vehicle, start=start,
                    table_reference=initial_reference(grid, vehicle) if start is not None else None)
    captured: list[tuple[int, ConicProblem, float]] = []

    def capture(stage, iteration) -> None:
        # called after each SCP iteration, before the next re-linearisation: scp.problem
        # holds the values of the solve just reported (and scp.v_ref its reference)
        if iteration is not None:
            constant = scp.problem.constant_kj + proximal_constant_kj(scp.problem, scp.v_ref)
            captured.append((iteration.iteration, _snapshot(scp.problem, constant), iteration.objective_mj * 1e3))
        if progress is not None:
            progress(stage, iteration)

    result = scp.run(eps_mps=eps_mps, max_iterations=max_iterations, progress=capture, release=True)
    problems = [(f"scp_{it:02d}.cbf", it, "scp", p, own) for it, p, own in captured]
    if result.optimum.drivable:
        fixed = build_fixed_speed_problem(grid, vehicle, result.optimum.v_mps)
        problems.append(("exact_redrive.cbf", None, "exact re-drive", fixed, None))
    out.mkdir(parents=True, exist_ok=True)
    for path in _earlier_files(out):
        path.unlink(missing_ok=True)
    listed = []
    for name, it, kind, problem, own in problems:
        what = f"SCP iteration {it}" if it is not None else "the exact re-drive of the optimum (speed fixed)"
        cbf = _cbf(problem, f"socp export: {what}, route '{route.name}', {grid.n_nodes} nodes (ds {ds:g} m).\n"
                            f"Units: kN, kJ, m/s, m^2/s^2, s; the objective in kJ (its constant as OBJBCOORD).\n"
                            f"1/2 x'Px: the variables after x are epigraphs t_i, (t_i, 1, sqrt(d_i) x_i) in QR.")
        write_cbf(out / name, cbf)
        if progress is not None:
            progress(f"Clarabel on {name}", None)
        sol = ConicSolver(problem, **REFERENCE_SETTINGS).solve()
        counts: dict[str, int] = {}
        for kind_, _ in cbf.cones:
            counts[kind_] = counts.get(kind_, 0) + 1
        listed.append(ExportedProblem(
            file=name, iteration=it, kind=kind, objective=float(sol.objective) if sol.solved else None,
            status=sol.status_name, n=cbf.n, m=cbf.m, nnz=cbf.nnz, cones=counts,
            clarabel_iterations=sol.ipm_iterations, clarabel_solve_s=sol.solve_time_s, scp_objective=own))
    index = {
        "format": INDEX_FORMAT,
        "route": route.name, "nodes": grid.n_nodes, "ds_m": ds, "powertrain": vehicle.powertrain,
        "objective_unit": "kJ",
        "form": ("CBF version 3: min c'y + c0 s.t. A y + b in cones, y free; y = (x, t): 1/2 x'Px = sum t_i at the "
                 "optimum, (t_i, 1, sqrt(P_ii) x_i) in QR"),
        "reference_solver": {"name": "clarabel", "settings": "Clarabel defaults (tolerances 1e-8)"},
        "scp": {"converged": result.converged, "status": result.status, "iterations": len(result.history)},
        "problems": [p.to_dict() for p in listed],
    }
    if produced_by is not None:
        index.update(produced_by)
    write_text(out / INDEX, json.dumps(index, indent=2, allow_nan=False, default=_json_default) + "\n")
    return Export(out_dir=out, problems=listed, nodes=grid.n_nodes, ds_m=ds, converged=result.converged,
                  status=result.status, wall_time_s=time.perf_counter() - begin, index=index)


def _json_default(x):
    if isinstance(x, np.generic):
        return x.item()
    raise TypeError(f"not JSON: {type(x).__name__}")


__all__ = ["INDEX", "Export", "ExportedProblem", "check_export_dir", "export_problems"]
