"""The DP's default grid, apart from the DP itself: the command line's help names these
sizes without importing the DP and its numba kernels (``socp --help`` must answer at once)."""

DEFAULT_N_SPEED = 81  # speed levels from 0 to the top speed limit
DEFAULT_N_BATTERY = 81  # battery-energy grid points (odd: 0 is one)
