"""Each arm's own time-optimal law and bound, and the time law along a coordination curve.

An arm alone rests at its sharp corners; along a coordination curve the
combined four-joint path ``sigma -> (q1(s1(sigma)), q2(s2(sigma)))`` is timed
with exact chain-rule derivatives, resting wherever an arm passes a sharp
corner while moving.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...chart.cell import Cell
from ...chart.scenario import Scenario
from ...chart.types import FloatArray
from ..model.curves import MonotoneCurve, QuadraticCurve
from ..model.motion import CurveMotion, joint_limits
from ..model.timelaw import TimeLaw
from .law_bounds import TimeBound, rest_to_rest_bound
from .laws import rest_to_rest_law
from .passes import CONVERGENCE, NO_JOINTS

#: Below this ``ds/dsigma`` an arm counts as at rest where it passes a sharp corner.
CORNER_SLOPE = 1e-9
#: Refinement share of the laws along coordination curves: they are candidates, timed to about 0.1 %.
CURVE_CONVERGENCE = 1e-3


def combined_path(scenario: Scenario | Cell, curve: MonotoneCurve | QuadraticCurve):
    """The four-joint path ``sigma -> (q1(s1(sigma)), q2(s2(sigma)))`` (``2 N`` joints in a cell) with exact
    chain-rule derivatives."""
    robots = scenario.robots

    def evaluate(sigma: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        s, ds, dds = curve.evaluate(sigma)
        parts = [robot.evaluate(s[:, i]) for i, robot in enumerate(robots)]
        q = np.concatenate([p[0] for p in parts], axis=1)
        dq = np.concatenate([p[1] * ds[:, i : i + 1] for i, p in enumerate(parts)], axis=1)
        ddq = np.concatenate(
            [p[2] * ds[:, i : i + 1] ** 2 + p[1] * dds[:, i : i + 1] for i, p in enumerate(parts)], axis=1
        )
        return q, dq, ddq

    return evaluate


def time_curve(
    scenario: Scenario | Cell, curve: MonotoneCurve | QuadraticCurve, convergence: float = CURVE_CONVERGENCE
) -> CurveMotion:
    """TOPPRA along a coordination curve (of two arms, or of every arm of a cell), resting wherever an arm
    passes a sharp corner while moving.

    An arm whose ``ds/dsigma`` vanishes where it reaches its corner is already
    at rest there, so the combined path has no kink and the other arm need not stop.
    ``convergence`` is :func:`~coordchart.schedule.timing.laws.time_optimal_law`'s.
    """
    stops = [0.0, 1.0]
    joints = [NO_JOINTS]
    for i, robot in enumerate(scenario.robots):
        crossing = curve.crossings(i, np.asarray(robot.corners))
        if crossing.size:
            moving = curve.evaluate(crossing)[1][:, i] > CORNER_SLOPE
            stops.extend(crossing[moving])
            joints.append(crossing[~moving])
        joints.append(curve.crossings(i, robot.path.joints))
    limits = joint_limits(scenario)
    law = rest_to_rest_law(
        combined_path(scenario, curve),
        np.unique(stops),
        limits[0],
        limits[1],
        np.unique(np.concatenate(joints)),
        convergence=convergence,
        knots=curve.sigma[1:-1],
    )
    return CurveMotion(curve, law)


def arm_law(
    scenario: Scenario, arm: int, interval: tuple[float, float] = (0.0, 1.0), convergence: float = CONVERGENCE
) -> TimeLaw:
    """Arm ``arm``'s own time-optimal rest-to-rest law over ``interval`` of s, resting at its sharp corners."""
    robot = scenario.robots[arm]
    return rest_to_rest_law(
        robot.evaluate,
        _stops(robot, interval),
        robot.arm.velocity_limit,
        robot.arm.acceleration_limit,
        robot.path.joints,
        convergence=convergence,
    )


def arm_bound(scenario: Scenario, arm: int, guide: TimeLaw | None = None) -> TimeBound:
    """Provable lower bounds on arm ``arm``'s times (:func:`~coordchart.schedule.timing.law_bounds.law_bound`).

    ``guide``, the arm's own law (:func:`arm_law`), places grid points where it is slow; the
    bound holds whatever it is.
    """
    robot = scenario.robots[arm]
    return rest_to_rest_bound(
        robot.evaluate,
        _stops(robot, (0.0, 1.0)),
        robot.arm.velocity_limit,
        robot.arm.acceleration_limit,
        robot.path.joints,
        guide,
    )


def _stops(robot, interval: tuple[float, float]) -> FloatArray:
    """The interval's ends and the sharp corners inside it."""
    lo, hi = interval
    return np.array([lo, *(c for c in robot.corners if lo < c < hi), hi])


@dataclass(frozen=True)
class ArmProfiles:
    """Each arm alone, from s = 0 to 1, resting at its sharp corners.

    Parameters
    ----------
    laws : tuple of TimeLaw
        The time-optimal laws at the full limits: ``T1*`` and ``T2*``, within
        :data:`~coordchart.schedule.timing.passes.CONVERGENCE` of the continuous optimum.
    bounds : tuple of TimeBound
        Provable lower bounds on every feasible law's times.
    """

    laws: tuple[TimeLaw, TimeLaw]
    bounds: tuple[TimeBound, TimeBound]

    @property
    def durations(self) -> tuple[float, float]:
        """``(T1*, T2*)``, s."""
        return self.laws[0].duration, self.laws[1].duration


def arm_profiles(scenario: Scenario) -> ArmProfiles:
    """Per-arm time-optimal laws and their lower bounds."""
    laws = (arm_law(scenario, 0), arm_law(scenario, 1))
    return ArmProfiles(laws, (arm_bound(scenario, 0, laws[0]), arm_bound(scenario, 1, laws[1])))
