"""Files and figures: atomic writes, tables and JSON, run outputs, provenance, CBF export,
figures on ``matplotlib.figure.Figure``; each powertrain's words and panels (``powertrains/``).

Imports only ``socp.model``, ``socp.assemble`` and ``socp.core`` below it
(tests/test_layers.py); nothing is imported here, so a sub-module loads only what it uses."""
