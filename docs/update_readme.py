"""Regenerate every command output block of README.md, and the figures it shows.

    python docs/update_readme.py            # every block (a few minutes)
    python docs/update_readme.py run dp     # only these blocks
    python docs/update_readme.py --list     # the block names

A block is the fenced block right after a line ``<!-- output: NAME -->`` in README.md. Each
NAME below runs the installed ``socp`` as a user would, in a scratch folder, and writes what
it printed (elided where the README says ``...``) into the block; the figures the README shows
are copied from the same runs. Run it on an idle machine: the timings are part of the output.
``tests/install/test_readme.py`` checks the figures in these blocks against tests/golden.py,
so a block left stale by a change of the figures fails a fast test.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

CHECKOUT = Path(__file__).resolve().parents[1]
README = CHECKOUT / "README.md"
SHARED = CHECKOUT.parent / "shared" / "cycles"
MARKER = re.compile(r"^<!-- output: ([\w-]+) -->\n```[^\n]*\n(.*?)^```$", re.M | re.S)


def socp(args: list[str], cwd: Path) -> str:
    """What ``socp ARGS`` prints on stdout (stderr, the progress line, is not a terminal here)."""
    done = subprocess.run(["socp", *args], cwd=cwd, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"socp {' '.join(args)} exited {done.returncode}:\n{done.stderr}")
    return done.stdout


def without_written(text: str) -> str:
    """The output less its closing ``Wrote ...`` lines (paths in a scratch folder)."""
    return "\n".join(line for line in text.rstrip().splitlines() if not line.startswith("Wrote ")).rstrip()


def block_run(work: Path) -> str:
    out = socp(["run", "--out", "o"], work)
    shutil.copy(work / "o" / "profile.png", CHECKOUT / "docs" / "example_line.png")
    return without_written(out)


BACKWARD = "Backward simulation (time domain, every step of the cycle):"  # the heading socp filter prints


def block_filter(work: Path) -> str:
    parts = []
    for name in ("braunschweig", "manhattan"):
        out = socp(["filter", name, "--out", name], work)
        lines = out.splitlines()
        start = lines.index(BACKWARD)
        parts.append("\n".join(lines[start + 1:start + 3]))
        shutil.copy(work / name / "filter.png", CHECKOUT / "docs" / f"filter_{name}.png")
    return BACKWARD + "\n" + "\n\n".join(parts)


def block_signals(work: Path) -> str:
    cycle = SHARED / "bus_tum_route91_measured.csv"
    out = socp(["filter", str(cycle), "--stops", str(cycle.with_name(cycle.stem + "_stops.csv")),
                "--signals", str(cycle.with_name(cycle.stem + "_signals.csv")), "--out", "o"], work)
    shutil.copy(work / "o" / "signals.png", CHECKOUT / "docs" / "signals_route91.png")
    lines = without_written(out).splitlines()
    # the route line, then the signals table with its first three and last rows
    head = lines[0]
    start = next(i for i, line in enumerate(lines) if line.startswith("Signals: "))
    table = lines[start:]
    rows = [i for i, line in enumerate(table) if re.match(r"^\s+\d+\s", line)]
    kept = table[:rows[3]] + ["  ..."] + [table[rows[-1]]] if len(rows) > 4 else table
    return "\n".join([head, "...", *kept])


def block_size(work: Path) -> str:
    out = socp(["size", str(CHECKOUT / "examples" / "size.toml"), "--out", "o", "--profiles"], work)
    shutil.copy(work / "o" / "size_cost.png", CHECKOUT / "examples" / "size_cost.png")
    return without_written(out)


def block_dp(work: Path) -> str:
    out = socp(["validate-dp"], work)
    lines = without_written(out).splitlines()
    gap = next(i for i, line in enumerate(lines) if line.startswith("gap DP - SCP"))
    tail = [line for line in lines if line.startswith("run time DP / SCP")]
    return "\n".join(["$ socp validate-dp          # ds 10 m, DP 81 speed levels x 81 battery points",
                      *lines[:gap + 1], "...", *tail])


def block_gtfs(work: Path) -> str:
    feed = "tests/data/gtfs_cairns"  # the excerpt of a real feed, at the path it has in the repository
    shutil.copytree(CHECKOUT / feed, work / feed)
    trip = "CNS2014-CNS_MUL-Weekday-00-4173208"
    made = socp(["gtfs", feed, "--trip", trip, "--out", "route.toml"], work)
    run = socp(["run", "route.toml", "--no-plot", "--out", "o"], work)
    return "\n".join([f"$ socp gtfs {feed} --trip {trip} --out route.toml", made.rstrip(),
                      "$ socp run route.toml --no-plot", without_written(run)])


def block_day(work: Path) -> str:
    """The example battery bus at 0.3 of its pack on the built-in line for 8 trips
    (examples/day.toml): refused without a charger, its smallest terminal charger, and the
    day at 1.5 times that power (its figure: docs/day.png)."""
    import json

    day = CHECKOUT / "examples" / "day.toml"
    done = subprocess.run(["socp", "day", str(day), "--charger-kw", "0", "--out", "o0", "--no-plot"], cwd=work,
                          capture_output=True, text=True)
    if done.returncode != 1:
        raise SystemExit(f"socp day --charger-kw 0 exited {done.returncode}, expected the error:\n{done.stderr}")
    refused = done.stderr.strip()
    out = socp(["day", str(day), "--min-charger", "--out", "o1", "--no-plot"], work)
    smallest = [line for line in out.splitlines() if line.startswith(("Smallest common charger", "Time:"))]
    power = json.loads((work / "o1" / "summary.json").read_text())["min_charger_kw"]
    strong = f"{1.5 * power:.1f}"
    shown = without_written(socp(["day", str(day), "--charger-kw", strong, "--trip-time", "--out", "o2"], work))
    shutil.copy(work / "o2" / "day.png", CHECKOUT / "docs" / "day.png")
    return "\n".join(["$ socp day examples/day.toml --charger-kw 0      # 8 trips, no charger at the terminal",
                       refused, "", "$ socp day examples/day.toml --min-charger", "...", *smallest, "",
                       f"$ socp day examples/day.toml --charger-kw {strong} --trip-time   # 1.5x the smallest", shown])


BLOCKS = {"run": block_run, "filter": block_filter, "signals": block_signals, "size": block_size, "dp": block_dp,
          "gtfs": block_gtfs, "day": block_day}


def main(argv: list[str]) -> int:
    if "--list" in argv:
        print("\n".join(BLOCKS))
        return 0
    unknown = [a for a in argv if a not in BLOCKS]
    if unknown:
        print(f"update_readme: unknown block {unknown[0]!r}; one of {', '.join(BLOCKS)}", file=sys.stderr)
        return 2
    wanted = argv or list(BLOCKS)
    text = README.read_text()
    found = {m.group(1) for m in MARKER.finditer(text)}
    missing = [name for name in wanted if name not in found]
    if missing:
        print(f"update_readme: README.md has no '<!-- output: {missing[0]} -->' block", file=sys.stderr)
        return 2
    outputs = {}
    for name in wanted:
        with tempfile.TemporaryDirectory() as tmp:
            print(f"{name} ...", file=sys.stderr, flush=True)
            outputs[name] = BLOCKS[name](Path(tmp))

    def replace(m: re.Match) -> str:
        name = m.group(1)
        if name not in outputs:
            return m.group(0)
        fence = m.group(0).split("\n", 2)[1]
        return f"<!-- output: {name} -->\n{fence}\n{outputs[name]}\n```"

    README.write_text(MARKER.sub(replace, text))
    print(f"README.md: {', '.join(wanted)} rewritten", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
