"""The ``socp`` command runs BLAS on one thread (set before numpy loads; its workers inherit
it), and keeps a user's own setting."""

import os
import subprocess
import sys

CHECK = "import socp.cli, os; print(os.environ['OPENBLAS_NUM_THREADS'], os.environ['MKL_NUM_THREADS'])"


def _run(tmp_path, **env):
    base = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    done = subprocess.run([sys.executable, "-c", CHECK], cwd=tmp_path, env={**base, **env}, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout.split()


def test_blas_runs_on_one_thread_unless_the_user_says_otherwise(tmp_path):
    assert _run(tmp_path) == ["1", "1"]
    assert _run(tmp_path, OPENBLAS_NUM_THREADS="3") == ["3", "1"]


def test_numpy_is_not_loaded_before_the_setting(tmp_path):
    done = subprocess.run([sys.executable, "-c", "import sys, socp.cli; print('numpy' in sys.modules)"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.stdout.strip() == "False", done.stderr  # numpy reads the variable when it loads, later
