"""Imported by the sweep's forkserver before it forks any worker (``backends._mp_context``):
the package's imports, and numba's kernels of a case (the schedule check's and the
re-linearisation's) loaded from numba's cache once, on a tiny grid, so that every worker of
every sweep of this process forks with them ready instead of loading them itself (a
worker's first case otherwise spends about 0.3 s there). No Python thread is started and no
Clarabel solver is made here (numba's set-up imports scipy.linalg, whose BLAS starts its
idle thread pool, as numpy's does when the server imports it; both are fork-aware). Only
an optimisation; a failure is ignored and each worker loads the kernels itself as before."""

from __future__ import annotations

from . import worker as _worker  # noqa: F401 - the imports a worker needs


def _warm() -> None:
    try:
        from ...assemble import build_scp_problem
        from ...core.reference import check_schedule, initial_reference
        from ...model import Vehicle, bundled_lines, load_route, make_grid

        grid = make_grid(load_route(bundled_lines()["dp_line"]), 50.0)
        vehicle = Vehicle()
        v = initial_reference(grid, vehicle, check_schedule(grid, vehicle))
        build_scp_problem(grid, vehicle, v)
    except Exception:  # noqa: BLE001 - only an optimisation
        pass


_warm()
