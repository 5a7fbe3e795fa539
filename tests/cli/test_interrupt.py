"""Ctrl+C and a reader that stops early end a command with one line (or none), never a
traceback. (The sweep's Ctrl+C, with its workers and the resume: tests/apps/test_sweep.py.)"""

import os
import signal
import time

import pytest

from socp_process import start

INTERRUPT_AFTER_S = 3.0  # inside the work of each command below (each takes 8 s or more)


@pytest.mark.parametrize("args", [
    ["run", "--ds", "2", "--no-plot", "--out", "out"],
    ["filter", "braunschweig", "--ds", "1", "--no-plot", "--out", "out"],
    ["validate-dp"],
])
def test_ctrl_c_ends_with_one_line(tmp_path, args):
    proc = start(*args, cwd=tmp_path, text=True)
    try:
        time.sleep(INTERRUPT_AFTER_S)
        assert proc.poll() is None, f"finished before the interrupt: {proc.communicate()}"
        os.killpg(proc.pid, signal.SIGINT)  # as a terminal sends it: to the whole process group
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130
    assert err == "socp: interrupted\n"
    assert not list(tmp_path.rglob("*.tmp"))  # no half-written file left behind


def test_output_into_a_reader_that_stops_early(tmp_path):
    """``socp cycles | head -2``: the reader closes the pipe, socp ends quietly."""
    proc = start("cycles", cwd=tmp_path, env={"PYTHONUNBUFFERED": "1"}, text=True)  # each line written at once
    header = proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read()
    proc.wait(timeout=60)
    assert header.startswith("name")
    assert err == ""
    assert proc.returncode == 0  # a line that met the closed pipe too (issue 21: one rule, quiet, 0)


def test_ctrl_c_beside_a_native_thread_ends_without_the_shutdown(tmp_path):
    """Interrupted while a thread of ours runs native code beside the command (the summary's
    reference drive, the sensitivities: ``core/ahead.py``), the process ends with 130 at once,
    without the interpreter's shutdown, which could end that thread inside Clarabel and abort
    (exit -6); with no such thread it shuts down as usual."""
    script = tmp_path / "interrupted.py"
    script.write_text(
        "import atexit, sys, threading, time\n"
        "import socp.cli, socp.core.ahead as ahead\n"
        "atexit.register(lambda: print('shut down', flush=True))\n"
        "def command(argv):\n"
        "    if sys.argv[1] == 'native':\n"
        "        threading.Thread(target=time.sleep, args=(30,), daemon=True,\n"
        "                         name=ahead.NATIVE_THREAD_PREFIX + 'test').start()\n"
        "    print('working', flush=True)\n"
        "    raise KeyboardInterrupt\n"
        "socp.cli._run = command\n"
        "sys.exit(socp.cli.main())\n")
    import subprocess
    import sys

    for kind, shut_down in (("native", False), ("none", True)):
        done = subprocess.run([sys.executable, str(script), kind], capture_output=True, text=True, timeout=60)
        assert done.returncode == 130 and done.stderr == "socp: interrupted\n", (kind, done)
        assert done.stdout.startswith("working\n") and ("shut down" in done.stdout) == shut_down, (kind, done.stdout)
