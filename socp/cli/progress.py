"""One progress line on stderr while a command works: the SCP level, iteration and delta,
or the stage, with the time elapsed. Shown only when stderr is a terminal (a log or a pipe
gets nothing) and never with ``--quiet``; it is cleared when the work is done."""

from __future__ import annotations

import os
import sys
import threading

TICK_S = 1.0  # the elapsed time is redrawn this often while a long solve runs


def _columns() -> int:
    try:
        return os.get_terminal_size(sys.stderr.fileno()).columns
    except (OSError, ValueError):
        return 0


def wanted(args) -> bool:
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


class Progress:
    """``with Progress(enabled, "socp run") as progress:`` then ``solve(..., progress=progress)``
    (called ``progress(stage, iteration)`` after every SCP iteration) or ``progress.say(text)``."""

    def __init__(self, enabled: bool, desc: str):
        self.enabled, self.desc = enabled, desc
        self._bar = None
        self._stages: list[str] = []
        self._stop = threading.Event()
        if enabled:
            from tqdm import tqdm

            # a terminal that reports no width (some emulators, a bare pty) still gets the line
            width = {"dynamic_ncols": True} if _columns() else {"ncols": 100, "nrows": 20}
            self._bar = tqdm(total=None, desc=desc, file=sys.stderr, leave=False, bar_format="{desc} [{elapsed}]",
                             **width)
            threading.Thread(target=self._tick, args=(self._bar,), daemon=True, name="socp-progress").start()

    def _tick(self, bar) -> None:
        while not self._stop.wait(TICK_S):
            bar.refresh()  # a closed bar ignores it

    def say(self, text: str) -> None:
        if self._bar is not None:
            self._bar.set_description_str(f"{self.desc}: {text}")

    def __call__(self, stage: str, iteration) -> None:
        if stage not in self._stages:
            self._stages.append(stage)
        level = f"level {len(self._stages)}, {stage}" if len(self._stages) > 1 else stage
        if iteration is None:
            self.say(f"{level}: exact re-drive and verification of the optimum")
        else:
            self.say(f"{level}: SCP iteration {iteration.iteration}, delta {iteration.delta_mps:.2e} m/s")

    def close(self) -> None:
        self._stop.set()
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


__all__ = ["Progress", "wanted"]
