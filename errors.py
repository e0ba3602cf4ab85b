"""Exception hierarchy of coordchart, importable from every layer, and Ctrl-C through solvers that swallow it.

One root, :class:`CoordChartError`; each subclass also derives from the
matching built-in so that callers who only know ``ValueError`` still catch it.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


class CoordChartError(Exception):
    """Root of every error raised on purpose by coordchart."""


class ScenarioError(CoordChartError, ValueError):
    """The scenario is invalid: a key, a value, reach, limits or a collision.

    The message is one sentence naming the robot, the key and the value.
    """


class ScenarioWarning(UserWarning):
    """The scenario is valid but a value looks like a mistake (a heading in degrees)."""


class NoCoordinationError(CoordChartError, RuntimeError):
    """The scenario is valid but no monotone collision-free coordination exists."""


class OutputError(CoordChartError, ValueError):
    """An output cannot be written where it is asked for: a file where a folder must go, or no write access.

    Raised before any work is done and before anything is written; the message names the path.
    """


class PlanningError(CoordChartError, RuntimeError):
    """A planning stage failed to produce any verified schedule."""


class _Interrupts:
    """Ctrl-C seen while a solver that swallows ``KeyboardInterrupt`` ran (IPOPT through CasADi does).

    CasADi turns a ``KeyboardInterrupt`` raised inside IPOPT into a solver
    status and returns; :func:`recording_interrupts` notes every SIGINT so
    that :func:`raise_if_interrupted` can raise it again once the solver is back.
    """

    def __init__(self) -> None:
        self.seen = False

    def note(self, signum: int, frame: FrameType | None) -> None:
        self.seen = True
        raise KeyboardInterrupt


_INTERRUPTS = _Interrupts()


@contextmanager
def recording_interrupts() -> Iterator[None]:
    """Note every Ctrl-C (SIGINT) while the block runs, then restore the handler there was.

    Only Python's own Ctrl-C handler is replaced: a process that ignores SIGINT (a study's worker) or
    handles it itself keeps its handler, and outside the main thread signals cannot be handled at all.
    """
    if threading.current_thread() is not threading.main_thread() or (
        signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield
        return
    previous = signal.signal(signal.SIGINT, _INTERRUPTS.note)
    _INTERRUPTS.seen = False
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def raise_if_interrupted() -> None:
    """Raise ``KeyboardInterrupt`` if a Ctrl-C was noted that a solver swallowed (:func:`recording_interrupts`)."""
    if _INTERRUPTS.seen:
        _INTERRUPTS.seen = False
        raise KeyboardInterrupt
