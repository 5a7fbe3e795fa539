"""Ctrl+C during Clarabel's solve stops the solve (conic._Interruptible): the solve runs in
Rust, which checks no signal, so without the termination callback a SIGINT waited for the
whole solve and the interrupt came only after it."""

import os
import signal
import threading
import time

import pytest

from socp.assemble import build_scp_problem
from socp.core.conic import ConicSolver
from socp.core.reference import initial_reference
from socp.model import Vehicle, line_path, load_route, make_grid

SIGNAL_AFTER_S = 0.05  # well inside the solve below (about a second, more under load)


@pytest.fixture(scope="module")
def big_solver():
    """The built-in line at 2 m: some 40 interior-point iterations, about a second."""
    grid = make_grid(load_route(line_path("example_line")), 2.0)
    vehicle = Vehicle()
    return ConicSolver(build_scp_problem(grid, vehicle, initial_reference(grid, vehicle)))


def _sigint_after(delay_s: float) -> threading.Timer:
    timer = threading.Timer(delay_s, os.kill, (os.getpid(), signal.SIGINT))
    timer.daemon = True
    timer.start()
    return timer


def test_a_signal_stops_the_solve_and_raises(big_solver):
    full = big_solver.solve()
    assert full.solved
    assert full.ipm_iterations > 10  # a solve long enough to be interrupted in its middle
    timer = _sigint_after(SIGNAL_AFTER_S)
    start = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        big_solver.solve()
    timer.join()
    took = time.perf_counter() - start
    info = big_solver._solver.get_info()
    assert str(info.status) == "CallbackTerminated"  # stopped by the signal, not solved to the end
    assert info.iterations < full.ipm_iterations
    assert took < full.solve_time_s  # the interrupt came before the solve would have ended
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # the handler is Python's again


def test_the_solver_solves_again_after_an_interrupt(big_solver):
    """The callback is gone with the solve: the next one runs to its end, as before."""
    sol = big_solver.solve()
    assert sol.solved
    assert str(big_solver._solver.get_info().status) == "Solved"


def test_a_handler_that_is_not_pythons_is_left_alone(big_solver):
    """Pool workers ignore SIGINT (apps/pool.py): the solve neither sees nor changes it."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        timer = _sigint_after(SIGNAL_AFTER_S)
        sol = big_solver.solve()
        timer.join()
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)
    assert sol.solved
