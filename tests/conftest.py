import sys
from pathlib import Path

import numpy as np
import pytest

from model import Vehicle, load_route, make_grid

DATA = Path(__file__).parent / "data"
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))  # the CVXPY peer lives in bench/
SHARED_CYCLES = Path(__file__).resolve().parents[2] / "shared" / "cycles"

# One table of tolerances for the tests (relative unless the name says otherwise).
TOL = {
    "fuel_vs_cvxpy": 1e-4,
    "update_vs_fresh": 1e-6,
    "kernel_twin": 1e-12,
    "physics_residual": 1e-9,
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


def rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


__all__ = ["DATA", "SHARED_CYCLES", "TOL", "rel", "np"]
