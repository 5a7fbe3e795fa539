"""The ``socp`` process freezes the garbage collector before its interpreter's shutdown
(what is alive then lives to the end: the shutdown's collections pass over it); a call of
``main()`` from Python (the tests, a script) does not."""

import gc
import subprocess
import sys

from socp.cli import main

AS_PROCESS = ("import gc, sys; sys.argv = ['socp', 'cycles']; from socp.cli import main; code = main(); "
              "print(gc.get_freeze_count(), code)")


def test_the_socp_process_freezes_the_collector_before_it_exits(tmp_path):
    # from a folder of its own: the checkout's socp/ (sources only) would shadow the install
    out = subprocess.run([sys.executable, "-c", AS_PROCESS], capture_output=True, text=True, timeout=120,
                         cwd=tmp_path)
    frozen, code = out.stdout.split()[-2:]
    assert code == "0" and int(frozen) > 10_000, out.stderr[-2000:]


def test_main_called_from_python_leaves_the_collector_alone(capsys):
    before = gc.get_freeze_count()
    assert main(["cycles"]) == 0
    assert gc.get_freeze_count() == before
