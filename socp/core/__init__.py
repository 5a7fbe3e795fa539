"""The solver: Clarabel's low-level API, row screening, the SCP loop and continuation, the
exact re-drive and the independent verification, ``Result`` and ``solve()``.

Imports only ``socp.model`` and ``socp.assemble`` below it (tests/test_layers.py); nothing is
imported here, so a sub-module loads only what it uses."""
