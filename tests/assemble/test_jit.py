"""The kernels' numba cache loaded without numba's set-up (``assemble/jit.py``): in a fresh
process whose cache holds the kernel, calling it imports none of the registries the set-up
loads, and it computes what its Python source does."""

import subprocess
import sys
import tempfile

import pytest

# a fresh process: the schedule's fastest drive (the kernel with its two helpers) and the
# re-linearisation, against the same source run by Python
CHILD = """
import sys
import numpy as np
from socp.assemble import build_scp_problem, kernels
from socp.assemble.jit import _LoadOnlyCache
from socp.core.reference import check_schedule, initial_reference
from socp.model import Vehicle, bundled_lines, load_route, make_grid

grid = make_grid(load_route(bundled_lines()["example_line"]), 10.0)
vehicle = Vehicle()
v = initial_reference(grid, vehicle, check_schedule(grid, vehicle))
build_scp_problem(grid, vehicle, v)
loaded = "numba.np.arraymath" not in sys.modules  # the context's refresh imports it
print(loaded, type(kernels.max_acceleration_pass._cache) is _LoadOnlyCache, type(kernels._update_kernel._cache)
      is _LoadOnlyCache, kernels.max_acceleration_pass.stats.cache_hits.total() >= 1)
"""


def _child(code: str) -> str:
    # not from the checkout: its socp/ folder (sources only) would shadow the installed package
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         cwd=tempfile.gettempdir())
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout.split()


def test_a_cached_kernel_loads_without_numbas_set_up():
    _child(CHILD)  # fills the cache where it was stale (that process compiles: its set-up runs)
    loaded, fast, fast_update, hit = _child(CHILD)
    assert (fast, fast_update) == ("True", "True")
    assert hit == "True", "the kernel did not come from the cache"
    assert loaded == "True", "the cache's load ran numba's set-up (numba.np.arraymath imported)"


SAME = """
import numpy as np
from socp.assemble import kernels
from socp.core import minimum_time
from socp.model import Vehicle, bundled_lines, load_route, make_grid

grid = make_grid(load_route(bundled_lines()["example_line"]), 10.0)
seen = []
real = kernels.max_acceleration_pass
minimum_time.max_acceleration_pass = lambda *a: seen.append(a) or real(*a)
minimum_time.minimum_time_profile(grid, Vehicle())
args = seen[0]
numba_z = real(*args)
python_z = real.py_func(*args)  # its helpers still numba's: the kernel's own loop in Python
print(np.array_equal(numba_z, python_z), len(seen), (numba_z > 0).sum())
"""


def test_the_loaded_kernel_computes_what_its_source_does():
    _child(SAME)
    same, calls, moving = _child(SAME)
    assert same == "True" and int(calls) >= 1 and int(moving) > 100


def test_a_load_that_fails_falls_back_to_numbas_own(monkeypatch):
    # a numba whose loaded code needs more than its runtime (its internals changed): the fast
    # load raises, and numba's own load_overload (with its set-up) serves instead
    from numba.core.caching import FunctionCache

    from socp.assemble import kernels
    from socp.assemble.jit import _LoadOnlyCache

    cache = kernels.max_acceleration_pass._cache
    if not isinstance(cache, _LoadOnlyCache):
        pytest.skip("this numba loads its cache its own way (plain njit(cache=True))")
    seen = []

    def broken(self, sig, ctx):
        raise RuntimeError("a registry this numba needs")

    monkeypatch.setattr(FunctionCache, "_load_overload", broken)
    monkeypatch.setattr(FunctionCache, "load_overload", lambda self, sig, ctx: seen.append(sig) or "numba's own")
    assert cache.load_overload("sig", None) == "numba's own" and seen == ["sig"]
