"""The names of the files each command writes into its output folder, importing nothing:
the folder check (``out_dir.py``) needs them before a command has loaded what writes them."""

FASTSIM_FILE = "cycle_fastsim.csv"  # FASTSim 3
FASTSIM2_FILE = "cycle_fastsim2.csv"  # FASTSim 2
RUN_FILES = ("profile.csv", "cycle.csv", FASTSIM_FILE, FASTSIM2_FILE, "signals.csv", "summary.json", "profile.png",
             "filter.png", "signals.png", "charging.csv", "day.csv", "day.png")  # run, filter, day (socp/io/day.py)
SWEEP_FILES = ("results.csv", "results.parquet", "sweep.json", "fuel.png", "fuel_heatmap.png")  # socp sweep
SIZE_FILES = ("size.json", "size_cost.png")  # socp size

__all__ = ["FASTSIM2_FILE", "FASTSIM_FILE", "RUN_FILES", "SIZE_FILES", "SWEEP_FILES"]
