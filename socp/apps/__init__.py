"""What is built on the solver: cycle filtering and the backward simulation, the DP check
(``dp/``), sweeps (``sweep/``), sizing, a day of trips, problem export; each powertrain's
sizing costs and DP stage (``powertrains/``).

Imports only the layers below it (model < assemble < core < io; tests/test_layers.py);
nothing is imported here, so the command line loads only the application it runs."""
