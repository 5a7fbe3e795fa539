"""A figure drawn in a process of its own, on a core the command leaves free.

``socp size`` solves one route at a time in its own process (on a small line: one route,
two sizes), so a second core idles while matplotlib's import (0.3-0.4 s) and the first
figure's set-up (fonts, 0.1 s) would contend with the solves for this process's GIL (a
thread does not overlap them: ``preload``). :class:`FigureProcess` starts ``python -m
socp.io.figure_process`` at the command's start; that process imports matplotlib and draws a
throw-away figure while this one solves, then waits for the figure's data (JSON on its
stdin) and writes the PNG. :meth:`FigureProcess.draw` hands the data over; :meth:`wait`
returns once the file is written. Any failure of the other process (it could not start, a
broken install, a bug) draws the figure here instead, where the error is raised as before.

Ctrl+C reaches the whole process group: the figure process ignores it and ends when this
process closes its stdin (or dies)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

DONE = b"written\n"  # what the figure process answers once the PNG is on disk


def _draw(kind: str, data: dict, path: str) -> None:
    from . import size_plots
    from .atomic import save_figure

    draw = {"size_cost": size_plots.draw_size_cost}[kind]  # the figures it draws, by name
    save_figure(draw(data), path)


class FigureProcess:
    """``python -m socp.io.figure_process``, started now; one figure drawn there."""

    def __init__(self, spawn: bool = True):
        """``spawn`` False: the figure is drawn here, matplotlib imported on a thread
        meanwhile (``preload``: one core, nothing to run it on)."""
        self.proc = None
        self.job = None  # (kind, data, path) handed over, drawn here if the process fails
        if spawn:
            try:
                self.proc = subprocess.Popen([sys.executable, "-m", __name__], stdin=subprocess.PIPE,
                                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
            except OSError:  # no process to start: the figure is drawn here
                self.proc = None
        if self.proc is None:
            from . import preload

            preload.start(preload.FIGURES)

    def draw(self, kind: str, data: dict, path: str | Path) -> None:
        """Hand the figure over (it is drawn while this process writes its other files)."""
        self.job = (kind, data, str(path))
        if self.proc is None:
            return
        try:
            self.proc.stdin.write(json.dumps({"kind": kind, "data": data, "path": str(path)}).encode() + b"\n")
            self.proc.stdin.close()
        except OSError:  # it is gone: drawn here
            self.close()

    def wait(self) -> Path:
        """The PNG written: by the other process, or here if it failed."""
        kind, data, path = self.job
        answer = b""
        if self.proc is not None:
            answer = self.proc.stdout.readline()  # before its shutdown: that is not waited for
            self.close()
        if answer != DONE:
            _draw(kind, data, path)
        return Path(path)

    def close(self) -> None:
        """End the other process: at once if it has no figure to draw (the command failed or
        was interrupted), else once it has written it (its stdin closed, it ends by itself)."""
        if self.proc is None:
            return
        if self.job is None:
            self.proc.kill()
        for pipe in (self.proc.stdin, self.proc.stdout):
            try:
                pipe.close()
            except OSError:
                pass
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.proc = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _serve() -> None:
    """The figure process: matplotlib imported and warmed up, then one figure from stdin."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the command's Ctrl+C ends it through its stdin
    from .size_plots import warm_up

    warm_up()
    line = sys.stdin.buffer.readline()
    if not line:  # the command ended without a figure
        return
    job = json.loads(line)
    _draw(job["kind"], job["data"], job["path"])
    sys.stdout.buffer.write(DONE)
    sys.stdout.flush()


if __name__ == "__main__":
    try:
        _serve()
    finally:  # nothing of this process outlives the PNG: its interpreter's shutdown is skipped
        sys.stdout.flush()
        os._exit(0)
