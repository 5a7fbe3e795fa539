"""``njit(cache=True)`` whose cached machine code loads without numba's full set-up.

numba loads a cached kernel through ``Cache.load_overload``, which first refreshes the
target context: it imports and registers every typing and lowering registry numba has
(its NumPy, linalg, random, cffi... implementations: 0.2-0.3 s, scipy.linalg and pycparser
imported on the way), which compiling needs and loading a library of machine code does
not; the one thing the loaded code needs is numba's runtime (NRT, its allocator), which is
initialised here. A cache miss compiles as before: numba's compiler refreshes the context
itself. The same machine code runs either way (numba's cache, keyed by signature and
source); only the kernels decorated here load so, and a numba whose cache has another
shape falls back to ``njit(cache=True)``.

Measured on the built-in line's first 6 intervals: the first kernel called (the schedule
check's) 0.28 s -> 0.06 s in a process that had imported the package."""

from __future__ import annotations

from numba import njit

try:
    from numba.core.caching import FunctionCache
    from numba.core.runtime import rtsys

    class _LoadOnlyCache(FunctionCache):
        """numba's per-function cache, loading without the context's refresh."""

        def load_overload(self, sig, target_context):
            try:
                rtsys.initialize(target_context)  # what a loaded library needs of the refresh
                with self._guard_against_spurious_io_errors():
                    return self._load_overload(sig, target_context)
            except Exception:  # noqa: BLE001 - a numba whose loaded code needs more: its own load
                return super().load_overload(sig, target_context)

    _ok = all(hasattr(FunctionCache, name) for name in ("_guard_against_spurious_io_errors", "_load_overload"))
except ImportError:  # another numba: its own loading
    _ok = False


def cached_njit(**options):
    """``numba.njit(cache=True, **options)`` loading its cache without the refresh."""
    jit = njit(cache=True, **options)

    def decorate(fn):
        kernel = jit(fn)
        if _ok and type(getattr(kernel, "_cache", None)) is FunctionCache:
            kernel._cache = _LoadOnlyCache(kernel.py_func)
        return kernel

    return decorate


__all__ = ["cached_njit"]
