"""Which verified schedules may be returned: the standoff they keep beyond the clearance.

Verified but touching is not enough: the slightest timing error or rounding
downstream would collide. Planning keeps a standoff beyond the clearance
(:func:`planning_standoff`) and a returned schedule keeps at least
:data:`KEPT_SHARE` of it (:func:`kept_standoff`); :func:`realize` verifies a
motion and its samples and makes the :class:`~coordchart.schedule.model.candidate.Candidate`.
"""

from __future__ import annotations

from ...chart.scenario import Scenario
from ..model.candidate import Candidate
from ..model.motion import Motion
from ..model.provenance import Provenance
from ..model.trajectory import sample
from ..model.verification import Verification
from .verify import verify_motion, verify_trajectory

#: Least link gap (length unit) kept by planned schedules beyond the clearance, against sampling between checks.
PLANNING_STANDOFF = 1e-3
#: ... but never more than this share of the longer arm's reach, so that a cell drawn in metres (or scaled
#: down) keeps the same relative standoff; cells of a reach of 50 length units or more keep :data:`PLANNING_STANDOFF`.
PLANNING_STANDOFF_PER_REACH = 2e-5


def planning_standoff(scenario: Scenario) -> float:
    """The link gap beyond the clearance planned schedules keep in this cell, length unit."""
    reach = max(sum(arm.links) for arm in scenario.arms)
    return min(PLANNING_STANDOFF, PLANNING_STANDOFF_PER_REACH * reach)


#: Share of the planning standoff (:func:`planning_standoff`) a returned schedule keeps as its least link gap
#: beyond the clearance: the baselines plan with the full standoff at sampled times.
KEPT_SHARE = 0.5


def kept_standoff(scenario: Scenario) -> float:
    """Least link gap beyond the clearance a returned schedule keeps in this cell, length unit."""
    return KEPT_SHARE * planning_standoff(scenario)


def short_of_standoff(scenario: Scenario, verification: Verification) -> str | None:
    """Why a verified schedule keeps too little beyond the clearance (:func:`kept_standoff`), or ``None``.

    Verified but touching is not enough: the slightest timing error or rounding downstream would collide.
    """
    slack, kept = verification.min_clearance - scenario.clearance, kept_standoff(scenario)
    return f"keeps only {slack:.3g} beyond the clearance, less than {kept:.3g}" if slack < kept else None


def realize(scenario: Scenario, made: Provenance, motion: Motion, dt: float) -> Candidate | str:
    """Verify a motion, sample it at ``dt`` and verify the samples; a :class:`Candidate` or why it failed."""
    planned = verify_motion(scenario, motion)
    trajectory, timed = sample(scenario, motion, dt)
    verification = planned.joined(verify_trajectory(scenario, trajectory))
    if not verification.passed:
        return "; ".join(verification.failures)
    return Candidate(made, trajectory.duration, trajectory, verification, timed, motion.duration)
