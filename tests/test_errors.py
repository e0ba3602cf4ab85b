"""The exception root, and Ctrl-C through a solver that swallows it (IPOPT through CasADi does)."""

from __future__ import annotations

import os
import signal
import threading

import casadi as ca
import pytest
from coordchart.errors import CoordChartError, OutputError, raise_if_interrupted, recording_interrupts
from support.cells import scenario


def test_every_error_has_the_root_and_its_builtin():
    assert issubclass(OutputError, CoordChartError) and issubclass(OutputError, ValueError)


def _swallowing_solver() -> str:
    """What CasADi does with a Ctrl-C inside IPOPT: the KeyboardInterrupt becomes a return status."""
    try:
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(10_000_000):  # the handler runs at the next bytecode boundary
            pass
    except KeyboardInterrupt:
        return "NonIpopt_Exception_Thrown"
    return "Solve_Succeeded"


@pytest.fixture
def python_ctrl_c(monkeypatch):
    """Python's own SIGINT handler, whatever the test runner's worker set (a parallel worker may ignore SIGINT)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_a_ctrl_c_the_solver_swallowed_is_raised_once_it_returns(python_ctrl_c):
    with recording_interrupts():
        assert _swallowing_solver() == "NonIpopt_Exception_Thrown"
        with pytest.raises(KeyboardInterrupt):
            raise_if_interrupted()
        raise_if_interrupted()  # noted once, raised once
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_ctrl_c_during_ipopt_ends_the_solve(monkeypatch, python_ctrl_c):
    """SIGINT sent while IPOPT iterates: solve() raises KeyboardInterrupt instead of carrying on."""
    from coordchart.schedule import solve

    real = ca.nlpsol

    def interrupted_nlpsol(*args, **kwargs):
        solver = real(*args, **kwargs)

        def call(*a, **k):
            threading.Timer(0.01, os.kill, (os.getpid(), signal.SIGINT)).start()
            return solver(*a, **k)

        call.stats = solver.stats
        return call

    monkeypatch.setattr(ca, "nlpsol", interrupted_nlpsol)
    with pytest.raises(KeyboardInterrupt):
        solve(scenario("corridor"), nlp="always")
