"""The two places where Python itself loses a Ctrl+C, made to happen on purpose: the command
must still end with ``socp: interrupted`` and 130 (socp/cli/interrupt.py). Before, the
interrupt in a finaliser was printed as "Exception ignored" and the command went on to exit
0; the one in code run from a string ended the process by SIGINT (status -2)."""

import subprocess
import sys

import pytest

# a command whose work meets the signal where the test says, then would go on for a while
SCRIPT = '''
import signal, sys, time
import socp.cli
import socp.cli.run

class Finaliser:
    def __del__(self):
        signal.raise_signal(signal.SIGINT)
        sum(range(1000))  # Python runs the handler here, inside the finaliser

def work(args):
    if sys.argv[1] == "finaliser":
        Finaliser()  # dropped at once
    else:
        eval("__import__('signal').raise_signal(2) or sum(range(1000))")
    for _ in range(100):
        time.sleep(0.05)  # the work carries on, unless the interrupt comes back
    print("the work went on to its end")
    return 0

socp.cli.run.run = work
sys.exit(socp.cli.main(["run"]))
'''


@pytest.mark.parametrize("where", ["finaliser", "string"])
def test_an_interrupt_python_would_lose_still_ends_the_command(tmp_path, where):
    # a module run as socp is (python -m; a script's SystemExit takes another way out of Python,
    # past its "unhandled interrupt" mark), and a file: python -c's code is code from a string
    (tmp_path / "command.py").write_text(SCRIPT)
    proc = subprocess.run([sys.executable, "-m", "command", where], cwd=tmp_path, capture_output=True, text=True,
                          timeout=60)
    assert (proc.returncode, proc.stderr, proc.stdout) == (130, "socp: interrupted\n", "")
