"""How soon the command line answers, as whole processes (issue 23, item 5: under 0.3 s).

Each command is timed beside a bare ``python -c pass`` in the same rounds, order alternated,
so that a busy machine shows as a busy baseline; the figure that matters is a command's
median beside the baseline's, and what it adds to it.

    python bench/bench_startup.py [--rounds 15] [--out bench/results/startup.json]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COMMANDS = {
    "python -c pass": [sys.executable, "-c", "pass"],
    "socp --version": [sys.executable, "-m", "socp", "--version"],
    "socp --help": [sys.executable, "-m", "socp", "--help"],
    "socp run --help": [sys.executable, "-m", "socp", "run", "--help"],
    "socp run --no-such-option": [sys.executable, "-m", "socp", "run", "--no-such-option"],
}
# the console script as a user types it, where it is installed beside this interpreter
SCRIPT = shutil.which("socp", path=str(Path(sys.executable).parent))
if SCRIPT:
    COMMANDS["socp --version (console script)"] = [SCRIPT, "--version"]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "startup.json")
    args = ap.parse_args(argv)
    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    with tempfile.TemporaryDirectory() as cwd:  # outside the checkout: the installed package
        for r in range(args.rounds):
            names = list(COMMANDS) if r % 2 == 0 else list(reversed(COMMANDS))
            for name in names:
                begin = time.perf_counter()
                subprocess.run(COMMANDS[name], cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                times[name].append(time.perf_counter() - begin)
    base = statistics.median(times["python -c pass"])
    rows = []
    print(f"{'command':36s} {'median s':>9s} {'min s':>7s} {'over python -c pass':>20s}")
    for name, ts in times.items():
        med = statistics.median(ts)
        rows.append({"command": name, "median_s": med, "min_s": min(ts), "over_baseline_s": med - base})
        print(f"{name:36s} {med:9.3f} {min(ts):7.3f} {med - base:+20.3f}")
    args.out.write_text(json.dumps({"rounds": args.rounds, "python": sys.version.split()[0], "rows": rows},
                                   indent=2) + "\n")
    print(f"Wrote {args.out}")


if __name__ == "__main__":
    main()
