"""The ``socp`` command run as a user runs it: in a process of its own."""

import os
import subprocess
import sys

COMMAND = [sys.executable, "-m", "socp"]


def socp(*args, cwd, timeout=300, env=None, **popen):
    """``socp ARGS`` to completion: the CompletedProcess (text stdout and stderr)."""
    return subprocess.run([*COMMAND, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})}, **popen)


def start(*args, cwd, env=None, **popen):
    """``socp ARGS`` started in a session of its own (its own process group, as a terminal's
    job), stdout and stderr piped unless given."""
    popen.setdefault("stdout", subprocess.PIPE)
    popen.setdefault("stderr", subprocess.PIPE)
    return subprocess.Popen([*COMMAND, *map(str, args)], cwd=cwd, start_new_session=True,
                            env={**os.environ, **(env or {})}, **popen)
