"""A task forked beside the work of this process: its result or its error comes back, and it runs here without fork."""

from __future__ import annotations

import os

import pytest
from coordchart.errors import PlanningError
from coordchart.schedule.io import forked
from coordchart.schedule.io.forked import run_beside


def test_the_forked_task_runs_in_another_process_and_its_result_comes_back():
    there, here = run_beside(os.getpid, "a process id", os.getpid)
    assert here == os.getpid() and there != here


def test_a_background_task_runs_at_a_lower_priority_and_this_process_keeps_its_own():
    mine = os.nice(0)
    child = forked.Forked.start(lambda: os.nice(0), "a niceness", niceness=1)
    assert child is not None
    assert child.result() == min(mine + 1, 19) and os.nice(0) == mine  # 19: the kernel's lowest priority


def test_the_arms_own_jerk_laws_are_started_at_the_background_priority(monkeypatch):
    from coordchart.schedule.planning.jerk import arms
    from support.cells import scenario

    asked = []
    monkeypatch.setattr(arms.Forked, "start", lambda task, what, niceness=0: asked.append(niceness))
    arms.PendingJerkProfiles.start(scenario("transit_a"))
    assert asked == [arms.BACKGROUND, arms.BACKGROUND] and arms.BACKGROUND > 0


def test_the_forked_tasks_error_is_raised_here():
    def fails():
        raise PlanningError("IPOPT could not time the segment")

    with pytest.raises(PlanningError, match="could not time"):
        run_beside(fails, "a law", lambda: None)


def test_a_child_that_ends_without_a_result_is_an_error_that_names_what_it_made():
    with pytest.raises(PlanningError, match="making robot 2's law ended without a result"):
        run_beside(lambda: os._exit(1), "robot 2's law", lambda: None)


def test_where_nothing_can_be_forked_both_run_here(monkeypatch):
    monkeypatch.setattr(forked.multiprocessing, "get_all_start_methods", lambda: ["spawn"])
    there, here = run_beside(os.getpid, "a process id", os.getpid)
    assert there == here == os.getpid()


def test_an_error_here_ends_the_forked_task():
    started = []
    real_start = forked.Forked.start.__func__

    def start(cls, task, what):
        started.append(real_start(cls, task, what))
        return started[-1]

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(forked.Forked, "start", classmethod(start))
        with pytest.raises(KeyboardInterrupt):
            run_beside(lambda: __import__("time").sleep(30), "a slow law", _interrupted)
    assert not started[0].child.is_alive()


def _interrupted():
    raise KeyboardInterrupt
