"""Filter driving cycles for electrified vehicles by convex optimisation.

After Murgovski, Hu, Johannesson and Egardt. ``solve(route, vehicle, ds)`` returns the
fuel-optimal speed profile and power split that the vehicle follows exactly, with an
exact re-check. ``ScpSolver`` is the lower layer (assemble once, update, solve).
"""

from ._version import __version__
from .model import InputError, Route, Vehicle, builtin_route, load_route, load_vehicle, make_grid, vehicle

from .core.api import DEFAULT_DS_M, solve
from .errors import InfeasibleError, ScheduleError, SocpError, SolverError
from .core.evaluate import Evaluation, evaluate_profile
from .core.result import Result, time_cycle
from .core.scp import ScpSolver
from .apps.sweep import sweep

__all__ = [
    "__version__",
    "DEFAULT_DS_M", "Evaluation", "InfeasibleError", "InputError", "Result", "Route", "ScheduleError",
    "ScpSolver", "SocpError", "SolverError", "Vehicle", "builtin_route", "evaluate_profile", "load_route",
    "load_vehicle", "make_grid", "solve", "sweep", "time_cycle", "vehicle",
]
