"""Turn a model into ``P, q, A, b, cones`` plus the map of every entry that changes."""

from .fixed_speed import build_fixed_speed_problem, em_force_bounds_n
from .power_split import battery_force
from .problem import KJ, KN, V_FLOOR_MPS, ConicProblem, UpdateSpec, row_subset
from .scp_problem import build_scp_problem, relinearise

__all__ = [
    "KJ", "KN", "V_FLOOR_MPS", "ConicProblem", "UpdateSpec", "battery_force", "build_fixed_speed_problem",
    "build_scp_problem", "em_force_bounds_n", "relinearise", "row_subset",
]
