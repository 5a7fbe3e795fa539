"""The commands as a user runs them, whole processes: this checkout against another commit.

    python bench/bench_commands.py --base-site /tmp/base-site [--rounds 2] [--only run,filter1m]

``--base-site``: a commit installed with ``pip install --no-deps --target SITE CHECKOUT``.
Per command and round, both sides in turn (the order alternating from round to round, so that
a drift of the machine's load cancels): wall time, CPU time of the whole process tree (the
figure process included), and what the command printed (``--json``: the fuel, and whether
both sides' summaries agree once their timings are left out). The load average is recorded
before and after: a second core that is busy elsewhere hides what the threads and the figure
process gain, so compare runs on an idle machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = {  # name: socp's arguments (the output folder is added)
    "run": ["run", "--json", "--quiet"],  # the built-in line at 10 m, with its figure
    "run2m": ["run", "--ds", "2", "--json", "--quiet", "--no-plot"],
    "filter": ["filter", "braunschweig", "--json", "--quiet"],  # 10 m, with its figures
    "filter1m": ["filter", "braunschweig", "--ds", "1", "--json", "--quiet", "--no-plot"],
}


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _without_timings(x):
    if isinstance(x, dict):
        return {k: _without_timings(v) for k, v in x.items() if not k.endswith("time_s") and k != "produced_by"}
    if isinstance(x, list):
        return [_without_timings(v) for v in x]
    return x


def largest_difference(a, b, path: str = "") -> tuple[float, str]:
    """The largest relative difference between two summaries' numbers (and where), or inf
    where their keys, lengths or other values differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            return float("inf"), f"{path}: keys {sorted(set(a) ^ set(b))}"
        return max((largest_difference(a[k], b[k], f"{path}/{k}") for k in a), default=(0.0, path))
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return float("inf"), f"{path}: lengths"
        return max((largest_difference(x, y, f"{path}[{i}]") for i, (x, y) in enumerate(zip(a, b))), default=(0.0, path))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if a == b:
            return 0.0, path
        return abs(a - b) / max(abs(a), abs(b)), path
    return (0.0, path) if a == b else (float("inf"), f"{path}: {a!r} against {b!r}")


def timed(args: list[str], site: str | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if site:
        env["PYTHONPATH"] = site
    with tempfile.TemporaryDirectory() as tmp:  # outside the checkout: the installed package
        cmd = [sys.executable, "-m", "socp", *args, "--out", str(Path(tmp) / "out")]
        cpu, begin = _children_cpu(), time.perf_counter()
        done = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True)
        wall, cpu = time.perf_counter() - begin, _children_cpu() - cpu
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} (PYTHONPATH={site}) failed: {done.stderr[-2000:]}")
    summary = json.loads(done.stdout)
    return {"wall_s": wall, "cpu_s": cpu, "fuel_mj": summary.get("fuel_mj"), "summary": _without_timings(summary)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base-site", required=True)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--only", default=",".join(COMMANDS), help="commands, comma-separated: " + ", ".join(COMMANDS))
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "commands.json")
    args = ap.parse_args(argv)
    names = args.only.split(",")
    sides = {"this": None, "base": args.base_site}
    runs = {name: {side: [] for side in sides} for name in names}
    load_before = os.getloadavg()
    for r in range(args.rounds):
        for name in names:
            for side in (("base", "this") if r % 2 == 0 else ("this", "base")):
                got = timed(COMMANDS[name], sides[side])
                runs[name][side].append(got)
                print(f"round {r + 1} {name:9s} {side:4s} {got['wall_s']:6.2f} s wall {got['cpu_s']:6.2f} s CPU "
                      f"fuel {got['fuel_mj']}", flush=True)
    out = {"command": "python bench/bench_commands.py " + " ".join(argv if argv is not None else sys.argv[1:]),
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "machine": platform.platform(),
           "cores": len(os.sched_getaffinity(0)), "load_average_before": load_before,
           "load_average_after": os.getloadavg(), "base_site": args.base_site, "commands": {}}
    for name in names:
        row = {"args": COMMANDS[name]}
        for side in sides:
            rs = runs[name][side]
            row[side] = {"wall_s": [x["wall_s"] for x in rs], "cpu_s": [x["cpu_s"] for x in rs],
                         "wall_s_median": statistics.median(x["wall_s"] for x in rs),
                         "cpu_s_median": statistics.median(x["cpu_s"] for x in rs), "fuel_mj": rs[0]["fuel_mj"]}
        row["wall_ratio_this_over_base"] = row["this"]["wall_s_median"] / row["base"]["wall_s_median"]
        row["cpu_ratio_this_over_base"] = row["this"]["cpu_s_median"] / row["base"]["cpu_s_median"]
        a, b = runs[name]["this"][0]["summary"], runs[name]["base"][0]["summary"]
        row["same_summary"] = a == b
        row["summary_largest_rel_diff"], row["summary_largest_rel_diff_at"] = largest_difference(a, b)
        fa, fb = row["this"]["fuel_mj"], row["base"]["fuel_mj"]
        row["fuel_rel_diff"] = abs(fa - fb) / abs(fb) if fa is not None and fb else None
        out["commands"][name] = row
        print(f"{name:9s} this {row['this']['wall_s_median']:6.2f} s against {row['base']['wall_s_median']:6.2f} s wall "
              f"({row['wall_ratio_this_over_base']:.2f}), CPU {row['cpu_ratio_this_over_base']:.2f}; "
              f"summaries within {row['summary_largest_rel_diff']:.1e} ({row['summary_largest_rel_diff_at']}), "
              f"fuel within {row['fuel_rel_diff']:.1e}")
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
