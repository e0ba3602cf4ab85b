"""The handshake plan: the braking that handshakes need, put into the plan itself.

Run with its handshakes it never waits on time, and its duration over the
minimum-time plan's is the price of safety under any timing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...chart.coordination import CoordinationChart
from ...chart.scenario import Scenario
from ...errors import PlanningError
from ..model.motion import ClockedMotion, Motion
from .handshakes import PAIRS, Handshake, _handshake, handshakes
from .margin import PlanTable
from .replay import CLOCK_SHARE, CURVE_SHARE, REPLAY_STEP, Faults, replay

#: Share of the limits :func:`handshake_plan`'s run brakes and speeds up at (its stopping curves a little less,
#: as in every replay): below :data:`CURVE_SHARE`, so that a replay of the plan with its handshakes, whose clocks
#: may brake at :data:`CLOCK_SHARE` on top of the plan's own braking, finds it slow enough wherever it checks.
PLAN_SHARE = 0.8


@dataclass(frozen=True)
class HandshakePlan:
    """A plan whose arms meet every handshake on time without having to brake for it.

    Parameters
    ----------
    motion : ClockedMotion
        The chosen plan as run with handshakes on time.
    conditions : list of Handshake
        The chosen plan's handshakes (same positions), timed on this plan.
    """

    motion: ClockedMotion
    conditions: list[Handshake]


def handshake_plan(scenario: Scenario, chart: CoordinationChart, motion: Motion, pairs: int = PAIRS) -> HandshakePlan:
    """The plan as its arms run it on time with its handshakes: slowed only where a wait point needs it.

    A minimum-time plan cannot meet its handshakes on time for free (module
    docstring): before a wait point whose condition is not yet met, the
    waiting arm must already be slow enough to stop there. This plan is that
    run, from :func:`replay` on time, its clocks at :data:`PLAN_SHARE` of
    the limits; each arm is its planned law on a
    clock (:class:`~coordchart.schedule.model.motion.ClockedMotion`), so it keeps every
    joint limit. Run with the same handshakes it never waits: wherever the
    arm must be able to stop it already is, by a margin. Its duration is what
    safety under any timing costs on time.

    Parameters
    ----------
    scenario : Scenario
    chart : CoordinationChart
    motion : Motion
        The plan, usually the fastest verified schedule.
    pairs : int
        Handshakes per chart obstacle (:func:`handshakes`).

    Returns
    -------
    HandshakePlan
        Not yet verified: :func:`coordchart.schedule.pipeline.solve.solve` verifies it like every schedule.

    Raises
    ------
    PlanningError
        If the run does not finish (the handshakes deadlock).
    """
    conditions = handshakes(chart, motion, pairs)
    # The stopping curves stay below what the clocks can brake, in the same ratio as a replay's own.
    curves = PLAN_SHARE * CURVE_SHARE / CLOCK_SHARE
    run = replay(scenario, motion, Faults.none(), conditions, curve_share=curves, clock_share=PLAN_SHARE)
    if not np.isfinite(run.cycle_time[0]):
        raise PlanningError("the schedule's handshakes do not let both arms finish")
    steps = round(run.cycle_time[0] / REPLAY_STEP) + 1
    clocked = ClockedMotion(motion, REPLAY_STEP, run.theta[:steps, 0], run.rate[:steps, 0], float(run.cycle_time[0]))
    table = PlanTable.of(clocked)
    return HandshakePlan(clocked, [_handshake(table, c.waiting - 1, c.wait_s, c.passed_s) for c in conditions])
