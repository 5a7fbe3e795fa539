"""Filter driving cycles for electrified vehicles by convex optimisation.

After Murgovski, Hu, Johannesson and Egardt. ``solve(route, vehicle, ds)`` returns the
fuel-optimal speed profile and power split that the vehicle follows exactly, with an
exact re-check. ``ScpSolver`` is the lower layer (assemble once, update, solve).
``filter_cycle(cycle)`` filters a recorded cycle; ``vehicle(**file_keys)`` builds a vehicle
in the units of the vehicle file. The method as implemented: ``docs/method.md``.

The names below are imported on first use, so ``import socp.cli`` (the ``socp`` command)
starts without loading the solver: a Ctrl-C while it loads is then the command's to handle.
"""

from __future__ import annotations

import importlib
import importlib.util

from ._version import __version__

# A source checkout on sys.path (the working folder) holds a socp/ without socp.model (the
# repository's model/ is installed as it): refuse it at once, as an eager import would, so
# that no half of it is left in sys.modules (a process pool's forkserver imports from there).
if importlib.util.find_spec(f"{__name__}.model") is None:
    raise ImportError(f"{__path__[0]} is not an installed socp (it lacks socp.model): pip install the package")

_EXPORTS = {  # name -> module that defines it
    "InputError": ".model", "Route": ".model", "Vehicle": ".model", "builtin_route": ".model",
    "load_route": ".model", "load_vehicle": ".model", "make_grid": ".model", "vehicle": ".model",
    "Signals": ".model", "read_signals": ".model",
    "DEFAULT_DS_M": ".core.api", "solve": ".apps.solve",
    "InfeasibleError": ".errors", "ScheduleError": ".errors", "SocpError": ".errors", "SolverError": ".errors",
    "PatternError": ".errors", "ReleasedError": ".errors", "InternalError": ".errors",
    "Evaluation": ".core.evaluate", "evaluate_profile": ".core.evaluate",
    "Result": ".core.result", "time_cycle": ".core.result",
    "ScpSolver": ".core.scp",
    "FilterResult": ".apps.filtering", "filter_cycle": ".apps.filtering", "filter_cycles": ".apps.filtering",
    "sweep": ".apps.sweep", "size": ".apps.sizing",
}


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name], __name__), name)
        globals()[name] = value  # the next look-up is a plain attribute
        return value
    try:  # a sub-package (socp.model, socp.core, ...) not imported yet
        return importlib.import_module(f".{name}", __name__)
    except ModuleNotFoundError as exc:
        if exc.name != f"{__name__}.{name}":  # the sub-package exists but lacks a dependency
            raise
        raise AttributeError(f"module 'socp' has no attribute '{name}'") from None


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))


__all__ = ["__version__", *sorted(_EXPORTS)]
