"""Figures drawn in a process of its own, on a core the command leaves free.

``socp size`` solves one route at a time in its own process (on a small line: one route,
two sizes), so a second core idles while matplotlib's import (0.3-0.4 s) and the first
figure's set-up (fonts, 0.1 s) would contend with the solves for this process's GIL (a
thread does not overlap them: ``preload``). ``socp run`` is the same: its solve holds one
core, and matplotlib's import and the profile's figure (1-2 s on the built-in line at 10 m)
come after it. :class:`FigureProcess` starts ``python -m socp.io.figure_process KIND...`` at
the command's start; that process imports matplotlib (and what the kinds draw from) and draws
a throw-away figure while this one solves, then reads each figure's data (pickled, on its
stdin; ``result``: the run's :class:`Result` itself) and writes the PNGs.
:meth:`FigureProcess.draw` hands a figure over; :meth:`wait` returns once every file is
written. Any failure of the other process (it could not start, a broken install, a bug)
draws the figures it did not answer here instead, where the error is raised as before.

Ctrl+C reaches the whole process group: the figure process ignores it and ends when this
process closes its stdin (or dies)."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

from .machine import cores

DONE = b"written\n"  # what the figure process answers once the PNG is on disk


def _draw(kind: str, data, path: str) -> None:
    from . import size_plots
    from .atomic import save_figure

    if kind == "size_cost":
        save_figure(size_plots.draw_size_cost(data), path)
        return
    from . import plots

    draw = {"result": plots.plot_result, "signals": plots.plot_signals}[kind]  # the figures it draws, by name
    draw(data, path)


def _warm_up(kinds) -> None:
    """What the figures of ``kinds`` need, imported and used once before the data come."""
    from .size_plots import warm_up

    if {"result", "signals"} & set(kinds):
        from . import plots  # noqa: F401 - the solver's modules it draws from, imported now
    warm_up()


def _handed(data):
    """``data`` as it crosses to the other process: a :class:`Result` without what lives in
    this process only (its threads: the reference drive beside the solve, taken first)."""
    from ..core.result import Result

    if isinstance(data, Result):
        import copy

        data.reference  # noqa: B018 - driven (or taken from its thread) here, sent along
        data = copy.copy(data)
        data._reference_ahead = None
    return data


def a_core_is_free(margin: float = 1.0) -> bool:
    """Whether this machine has a core beside this process's that nothing else uses: its
    cores less the load average (the last minute's runnable processes, a previous run of
    socp's own included) at least ``margin``. Where none is, a figure process costs more than
    it hides (its own imports of the solver and matplotlib, 0.7 s more CPU for ``socp run``'s
    figure on the built-in line; under a load of 2.3-2.9 on 2 cores 1.9 s more wall), so the
    figure is drawn here; at a load of 1.1 it saved 0.45 s of 3.6 (three runs each)."""
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):  # no load average here (Windows): the cores alone
        load = 0.0
    return cores() - load >= margin


class FigureProcess:
    """``python -m socp.io.figure_process KIND...``, started now; the figures handed over
    are drawn there (``kinds``: those it warms up for)."""

    def __init__(self, spawn: bool = True, kinds=("size_cost",)):
        """``spawn`` False: the figures are drawn here, matplotlib imported on a thread
        meanwhile (``preload``: one core, nothing to run it on)."""
        self.proc = None
        self.jobs: list[tuple] = []  # (kind, data, path) handed over, drawn here if the process fails
        self._writer = None  # the thread that writes the last figure's data to the other process
        self.drawn_there = 0  # of the figures handed over, those the other process wrote (after wait)
        if spawn:
            try:
                # from a neutral folder: ``-m`` puts the working folder first on sys.path, and a
                # source checkout's socp/ there is not the installed package (paths go absolute)
                self.proc = subprocess.Popen([sys.executable, "-m", __name__, *kinds], stdin=subprocess.PIPE,
                                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                             cwd=tempfile.gettempdir())
            except OSError:  # no process to start: the figures are drawn here
                self.proc = None
        if self.proc is None:
            from . import preload

            preload.start(preload.FIGURES)

    def draw(self, kind: str, data, path: str | Path) -> None:
        """Hand a figure over (it is drawn while this process writes its other files)."""
        path = str(Path(path).absolute())  # the other process works in another folder
        self.jobs.append((kind, data, path))
        if self.proc is None:
            return
        try:
            frame = pickle.dumps((kind, _handed(data), path), protocol=pickle.HIGHEST_PROTOCOL)
        except (pickle.PicklingError, TypeError, AttributeError):  # data it cannot take: drawn here
            self._give_up()
            return
        # written on a thread: a pipe holds 64 KiB, and the other process reads only after its
        # imports, which this one need not wait for (a 2 m result is a few MB)
        previous = self._writer

        def write():
            if previous is not None:
                previous.join()  # in the order handed over
            try:
                self.proc.stdin.write(frame)
                self.proc.stdin.flush()
            except (OSError, ValueError, AttributeError):  # it is gone (or closed): wait() draws here
                pass

        self._writer = threading.Thread(target=write, daemon=True, name="socp-figure-data")
        self._writer.start()

    def wait(self) -> Path:
        """Every PNG handed over written: by the other process, or here where it failed
        (in the order handed over); the last one's path."""
        answered = 0
        if self._writer is not None:
            self._writer.join()
        if self.proc is not None:
            try:
                self.proc.stdin.close()  # no more figures: it ends after the last
            except OSError:
                pass
            while answered < len(self.jobs) and self.proc.stdout.readline() == DONE:
                answered += 1
            self.close()
        self.drawn_there = answered
        for kind, data, path in self.jobs[answered:]:
            _draw(kind, data, path)
        return Path(self.jobs[-1][2]) if self.jobs else None

    def _give_up(self) -> None:
        """The other process will draw nothing more: ended now; :meth:`wait` draws here."""
        if self._writer is not None:
            self._writer.join()
        self.proc.kill()
        self.close()

    def close(self) -> None:
        """End the other process: at once if it has no figure to draw (the command failed or
        was interrupted), else once it has written them (its stdin closed, it ends by itself)."""
        if self.proc is None:
            return
        if not self.jobs:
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


def _serve(kinds) -> None:
    """The figure process: matplotlib imported and warmed up, then each figure from stdin
    until it closes, a line on stdout for each PNG written."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the command's Ctrl+C ends it through its stdin
    _warm_up(kinds)
    while True:
        try:
            kind, data, path = pickle.load(sys.stdin.buffer)  # from the command that started this process
        except EOFError:  # no more figures
            return
        _draw(kind, data, path)
        sys.stdout.buffer.write(DONE)
        sys.stdout.flush()


if __name__ == "__main__":
    try:
        _serve(sys.argv[1:])
    finally:  # nothing of this process outlives the PNG: its interpreter's shutdown is skipped
        sys.stdout.flush()
        os._exit(0)
