"""Defaults that the solver and the command line share: one place for each, importing
nothing, so that the parsers name them without loading the solver (``socp --help``)."""

DEFAULT_DS_M = 10.0  # node spacing of the distance grid
DEFAULT_EPS_MPS = 1e-3  # the SCP's stopping tolerance, eq. (25): mean |v_ref - v*| over the route
DEFAULT_MAX_ITERATIONS = 20  # the SCP's limit on convex solves (core.scp's default, and the sweep's)

__all__ = ["DEFAULT_DS_M", "DEFAULT_EPS_MPS", "DEFAULT_MAX_ITERATIONS"]
