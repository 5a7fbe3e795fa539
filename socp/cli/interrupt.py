"""Ctrl+C ends every command, at any moment, with ``socp: interrupted`` and exit code 130.

Python raises KeyboardInterrupt wherever its main thread is when the signal is handled, and
two places there lose it:

- a ``__del__`` or weakref callback (numba's LLVM objects are disposed of so, while its
  cache loads): Python prints "Exception ignored in ..." and carries on; the command then
  finished its work and exited 0;
- code run from a string (``exec``/``eval`` of source: numpy's f2py, numba, inspect): the
  interrupt propagates and is caught, but Python has marked it "unhandled" on its way out
  of the string's code and kills the process with SIGINT at exit (status -2, not 130).

So while a command runs, SIGINT inside such code is handed back to the process a moment
later (``REDELIVER_S``), when it is elsewhere. (Clarabel's solve, which checks no signal,
is stopped by ``core/conic.py``.)"""

from __future__ import annotations

import os
import signal
import sys
import threading

REDELIVER_S = 0.01  # the signal comes back this soon: a finaliser or a string's code is short
STRING_CODE = "<string>"  # the file name of code that exec/eval compiled from source


def _redeliver() -> None:
    timer = threading.Timer(REDELIVER_S, os.kill, (os.getpid(), signal.SIGINT))
    timer.daemon = True
    timer.start()


class InterruptGuard:
    """``with InterruptGuard():`` around a command (in the main thread; elsewhere, and
    where SIGINT is not Python's default handler, it changes nothing)."""

    def __init__(self):
        self._home = None
        self._hook = None

    def _on_sigint(self, signum, frame) -> None:
        f = frame if frame is not None else sys._getframe(1)
        while f is not None and f is not self._home:
            if f.f_code.co_filename == STRING_CODE:
                _redeliver()
                return
            f = f.f_back
        signal.default_int_handler(signum, frame)  # raises KeyboardInterrupt

    def _unraisable(self, unraisable) -> None:
        if unraisable.exc_type is not None and issubclass(unraisable.exc_type, KeyboardInterrupt):
            _redeliver()
            return
        self._hook(unraisable)

    def __enter__(self) -> "InterruptGuard":
        if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self._home = sys._getframe(1)
            self._hook = sys.unraisablehook
            sys.unraisablehook = self._unraisable
            signal.signal(signal.SIGINT, self._on_sigint)
        return self

    def __exit__(self, *exc) -> None:
        if self._hook is None:
            return
        signal.signal(signal.SIGINT, signal.default_int_handler)
        sys.unraisablehook = self._hook
        self._hook = self._home = None


__all__ = ["InterruptGuard", "REDELIVER_S"]
