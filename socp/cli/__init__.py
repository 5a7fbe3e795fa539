"""Command line: ``socp run``, ``socp filter``, ``socp day``, ``socp cycles``, ``socp sweep``,
``socp validate-dp``, ``socp export``, ``socp gtfs`` (see ``socp --help``); one module per sub-command.

A thin layer over the public API: errors of the package (and a file the system refuses)
become a one-line message and exit code 1; a result that is not converged and verified
exits with 2; Ctrl+C, at any moment, prints ``socp: interrupted`` and exits with 130 (``interrupt.py``); output piped into a
reader that stops early (``| head``) ends quietly with exit code 0, in every command. Each
sub-command module imports what it runs only when it runs, so ``--help`` stays fast."""

from __future__ import annotations

import argparse
import gc
import os
import sys
import threading

# BLAS on one thread, set before anything loads numpy (which reads it then), for this
# process and the workers it starts: the solver's dense products are vector-sized, and
# OpenBLAS's own threads on a busy or shared machine (a sweep's workers on every core) made a
# dot of 38 000 entries 8-10 ms instead of 0.02 ms; the sensitivities of Braunschweig
# filtered at 2 m took 6.7 s against 2.4 s (Clarabel and the sparse algebra use no BLAS).
# A user's own setting is kept.
for _threads in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_threads, "1")

from .. import __version__  # noqa: E402 - after the BLAS setting above
from . import cycles, day, dp, export, filter as filter_cmd, gtfs, run, size, sweep  # noqa: E402

_COMMANDS = (run, filter_cmd, day, cycles, sweep, size, dp, export, gtfs)  # in the order ``socp --help`` lists them
INTERRUPTED = 130  # the shell's code for a command ended by SIGINT


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="socp", description="Filter driving cycles for electrified vehicles by convex optimisation.")
    p.add_argument("--version", action="version", version=f"socp {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    for command in _COMMANDS:
        command.add_parser(sub)
    return p


def _run(argv: list[str] | None) -> int:
    args = _parser().parse_args(argv)  # --help, --version and argument errors end here, at once
    from ..errors import SocpError  # imports the model (numpy): only for a command that runs

    args.argv = sys.argv[1:] if argv is None else list(argv)  # recorded in what the command writes
    args.own_process = argv is None  # the socp process itself, not a call from Python (main)
    try:
        code = args.func(args)
        sys.stdout.flush()  # a closed pipe shows here, not as a traceback at interpreter exit
        return code
    except SocpError as exc:  # InputError included
        from .messages import name_flag

        print(f"socp: error: {name_flag(exc)}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        raise  # main's: the reader is gone, not an error of ours
    except OSError as exc:  # the system refused a file late (disk full, a mount gone): one line, no traceback
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"socp: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1


def _guarded(argv: list[str] | None) -> int:
    from .interrupt import InterruptGuard

    try:
        with InterruptGuard():  # an interrupt that Python would lose comes back (interrupt.py)
            return _run(argv)
    except KeyboardInterrupt:
        try:
            print("socp: interrupted", file=sys.stderr)
        except OSError:
            pass
        return INTERRUPTED
    except BrokenPipeError:
        # the reader is gone (``socp cycles | head``): what is left to print goes nowhere
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):  # stdout is not a file descriptor (embedded, tests)
            pass
        return 0  # as for every command: what was printed was all the reader asked for


def _native_threads_alive() -> bool:
    """Whether a thread of ours may be inside Clarabel's or qdldl's native code (``core/ahead.py``)."""
    if "socp.core.ahead" not in sys.modules:
        return False
    prefix = sys.modules["socp.core.ahead"].NATIVE_THREAD_PREFIX
    return any(t.is_alive() and t.name.startswith(prefix) for t in threading.enumerate())


def main(argv: list[str] | None = None) -> int:
    code = _guarded(argv)
    if argv is None and code == INTERRUPTED and _native_threads_alive():
        # interrupted while a thread of ours solves beside the command (the summary's
        # reference drive, the sensitivities): at the interpreter's shutdown Python ends such
        # a daemon thread with pthread_exit when it next takes the GIL, and that unwinding
        # through native frames aborts the process (exit -6 instead of 130, once in CI at 3 s
        # into ``socp run --ds 2``). Its work is abandoned anyway, and every file and process
        # of the command was closed on the way here: end without the shutdown
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(code)
    if argv is None:  # the ``socp`` process itself, about to exit (not a call from Python, as the tests'):
        # what lives now lives to the end; frozen, the interpreter's shutdown collections
        # pass over it (0.2-0.3 s of CPU after a solve and a figure: numba's and matplotlib's
        # objects)
        gc.freeze()
    return code


__all__ = ["main"]
