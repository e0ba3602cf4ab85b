"""A task run in a forked child while this process works on, its result sent back through a pipe.

Independent work of a fraction of a second or more (each arm's own
jerk-limited law, the smoothed plan, every other figure of the figure
worker) shares the machine's cores this way instead of waiting its turn,
which on two cores takes two such tasks from the sum of their times toward
half of it. Where no process can be forked (no ``fork`` start method, or a
daemonic process, as a pool's worker is) :meth:`Forked.start` gives ``None``
and the caller runs the task itself.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from ...errors import PlanningError

Outcome = TypeVar("Outcome")


@dataclass
class Forked(Generic[Outcome]):
    """A task running in a forked child; :meth:`result` waits for it.

    Attributes
    ----------
    what : str
        What the task makes, for the error if the child ends without it.
    """

    what: str
    child: Any
    receiver: Any

    @classmethod
    def start(cls, task: Callable[[], Outcome], what: str, niceness: int = 0) -> Forked[Outcome] | None:
        """``task`` started in a forked child, or ``None`` if no child can be forked here.

        ``niceness`` is added to the child's (``os.nice``): a task whose result is wanted only later yields the
        core to the work that is wanted first.
        """
        if "fork" not in multiprocessing.get_all_start_methods() or multiprocessing.current_process().daemon:
            return None
        context = multiprocessing.get_context("fork")
        receiver, sender = context.Pipe(duplex=False)
        child = context.Process(target=_send_result, args=(task, sender, niceness), daemon=True)
        child.start()
        sender.close()
        return cls(what, child, receiver)

    def result(self) -> Outcome:
        """The task's result, raising what it raised.

        Raises
        ------
        PlanningError
            The child ended without a result.
        """
        try:
            outcome = self.receiver.recv()
        except EOFError:
            raise PlanningError(f"the process making {self.what} ended without a result") from None
        finally:
            self.receiver.close()
            self.child.join()
        if isinstance(outcome, BaseException):
            raise outcome
        return outcome

    def cancel(self) -> None:
        """End the child without its result (it may be blocked sending one)."""
        self.child.terminate()
        self.child.join()
        self.receiver.close()


def run_beside(task: Callable[[], Outcome], what: str, meanwhile: Callable[[], Any]) -> tuple[Outcome, Any]:
    """``task`` in a forked child while ``meanwhile`` runs here (both here, one after the other, where no child
    can be forked): ``(task's result, meanwhile's result)``."""
    forked = Forked.start(task, what)
    try:
        here = meanwhile()
    except BaseException:
        if forked is not None:
            forked.cancel()
        raise
    return (forked.result() if forked is not None else task()), here


def _send_result(task: Callable[[], Any], sender, niceness: int) -> None:
    """Run ``task`` in the child (``niceness`` lower in priority) and send back its result or its exception."""
    try:
        if niceness:
            os.nice(niceness)
    except OSError:  # a host that refuses the change: the task runs at this process's priority
        pass
    try:
        outcome = task()
    except BaseException as error:  # every failure goes back to the parent, which raises it
        outcome = error
    sender.send(outcome)
    sender.close()
