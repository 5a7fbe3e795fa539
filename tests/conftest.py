import sys
from pathlib import Path

# The tests exercise the installed package. The checkout's socp/ folder is not that package
# (model/ and assemble/ become socp.model and socp.assemble only when installed), and
# ``python -m pytest`` puts the working directory first on sys.path: take it off again.
_CHECKOUT = Path(__file__).resolve().parents[1]
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _CHECKOUT]

import numpy as np
import pytest

from socp.model import Vehicle, load_route, make_grid

DATA = Path(__file__).parent / "data"
sys.path.insert(0, str(_CHECKOUT / "bench"))  # the CVXPY peer lives in bench/
sys.path.insert(0, str(Path(__file__).parent))  # golden.py, for tests in sub-folders
SHARED_CYCLES = Path(__file__).resolve().parents[2] / "shared" / "cycles"

# One table of tolerances for the tests (relative unless the name says otherwise): an
# assertion whose figure means one of these uses it, never a literal of its own.
TOL = {
    "fuel_vs_cvxpy": 1e-4,
    "update_vs_fresh": 1e-6,
    "kernel_twin": 1e-12,
    "physics_residual": 1e-9,
    # the verification's own tolerance (socp.core.verify.REL_TOL, of a rating): limits
    # re-checked independently in the tests are held to what the project claims
    "verification": 1e-5,
    # pinned figures (golden.py): far below any physical change, above round-off between machines
    "golden_fuel": 1e-8,
    "golden_figure": 1e-7,
    # FASTSim's distance driven against the written cycle's (its 4-decimal distance column)
    "fastsim_distance_m": 1e-3,
    # a CBF file read back and re-solved against the objective in its index.json
    "cbf_objective": 1e-6,
    # one figure computed twice by other arithmetic (a closed form against a loop, sums in
    # another order): round-off only
    "round_off": 1e-12,
    # one optimum reached by the SCP from another start (a warm start, continuation, a
    # tight start, another process's): both stop at eps (1e-3 m/s), a fraction of it in fuel
    "scp_from_another_start": 1e-4,
}


@pytest.fixture(scope="session")
def short_route():
    return load_route(DATA / "short_line.toml")


@pytest.fixture(scope="session")
def vehicle():
    return Vehicle()


@pytest.fixture(scope="session")
def short_grid(short_route):
    return make_grid(short_route, 10.0)


@pytest.fixture(scope="session")
def builtin_result():
    import socp

    return socp.solve(socp.builtin_route(), ds=10.0)


def day_toml(repeat: int = 3, charger_kw: float = 100.0, name: str = "CLI day") -> str:
    """A day file's text: ``repeat`` trips of the charger test line on a small battery bus, a
    charger of ``charger_kw`` at the terminal during each 120 s layover."""
    return f'''name = "{name}"
ds = 10.0
repeat = {repeat}
[vehicle]
powertrain = "battery-electric"
battery_energy_min_kwh = 0.5
battery_energy_max_kwh = 2.4
auxiliary_power_kw = 10.0
[[trips]]
route = "{DATA / 'charger_line.toml'}"
layover_s = 120.0
charger_kw = {charger_kw}
'''


def rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


__all__ = ["DATA", "SHARED_CYCLES", "TOL", "rel", "np"]


def without_timings(summary):
    """A summary less its timings (``*time_s``: wall clocks differ from run to run)."""
    if isinstance(summary, dict):
        return {k: without_timings(v) for k, v in summary.items() if not k.endswith("time_s")}
    if isinstance(summary, list):
        return [without_timings(v) for v in summary]
    return summary
