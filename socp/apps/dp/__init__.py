"""The DP check: a dynamic-programming solution of the *original* (non-convexified) discrete
problem, to measure the convexification against (docs/method.md, section 8).

``solve.py`` the DP (its method in the module's docstring), ``kernels.py`` its numba kernels,
``result.py`` what it returns, ``compare.py`` the SCP beside it (``socp validate-dp``),
``grid.py`` its default grid sizes. The names below are imported on first use: the command
line reads the grid sizes without loading numba and the solver."""

from __future__ import annotations

import importlib

from .grid import DEFAULT_N_BATTERY, DEFAULT_N_SPEED

_EXPORTS = {  # name -> module that defines it
    "DPResult": ".result", "compare": ".compare",
    **{name: ".solve" for name in ("DEFAULT_MU_RTOL", "DEFAULT_TIME_TOL_S", "Reach", "battery_reach", "charge_penalty",
                                   "needs_battery_state", "segment_columns", "solve_dp", "speed_levels",
                                   "stop_drains_j", "stretch_to_budgets", "warm_up")},
}


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name], __name__), name)
    globals()[name] = value  # the next look-up is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))


__all__ = ["DEFAULT_N_BATTERY", "DEFAULT_N_SPEED", *sorted(_EXPORTS)]
