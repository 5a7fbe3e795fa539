"""Turn a model into ``P, q, A, b, cones`` plus the map of every entry that changes.

Only this package knows where a column or a row lives: callers ask the problem's
``layout`` (``layout.py``) for the speeds, forces and battery energy of a solution."""

from .fixed_speed import build_fixed_speed_problem
from .layout import FixedSpeedLayout, ScpLayout
from .problem import V_FLOOR_MPS, ConicProblem, UpdateSpec, row_subset
from .scp_problem import build_scp_problem, relinearise

__all__ = [
    "V_FLOOR_MPS", "ConicProblem", "FixedSpeedLayout", "ScpLayout", "UpdateSpec", "build_fixed_speed_problem",
    "build_scp_problem", "relinearise", "row_subset",
]
