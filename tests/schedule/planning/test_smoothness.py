"""Exported accelerations without chatter, and arms that wait at rest instead of creeping (no jerk limit).

A time-optimal rest-to-rest motion of one arm alternates between accelerating
and braking arcs: each joint's acceleration changes sign where the arm turns
from speeding up to braking and where its path's curvature turns, a handful
of times per motion. The bundled motions last 1-1.6 s over at most three path
pieces, so even two such switches per piece and arm give at most 8 per
second. A sawtooth between the limits (what an optimizer leaves where an arm
creeps) gives far more: the corridor's robot 2 had 16 per second before its
creeping end was settled (:func:`coordchart.schedule.model.curves.settled`).
"""

from __future__ import annotations

import numpy as np
import pytest
from coordchart.schedule.model.motion import joint_limits
from support.cells import FEASIBLE, solved

#: A sign change counts only from below -HYSTERESIS to above +HYSTERESIS of the limit, or back.
HYSTERESIS = 0.1
#: Sign changes per second allowed per joint (see the module docstring).
MOST_CHANGES_PER_SECOND = 8.0
#: Speeds (units of s per s) below this share of an arm's top speed, but not at rest, count as creeping.
CREEPING = 0.01
#: Below this speed (1/s) an arm is at rest (the rest of a sampled motion is exact up to rounding).
AT_REST = 1e-6
#: Creeping allowed per arm, s: passing through the band on the way to or from rest takes a few ms.
MOST_CREEPING = 0.03


def sign_changes(values: np.ndarray, level: float) -> int:
    """How often ``values`` (shape (n,)) goes from <= -level to >= level or back."""
    state, changes = 0, 0
    for value in values:
        side = 1 if value >= level else -1 if value <= -level else 0
        if side and side != state:
            changes += state != 0
            state = side
    return changes


def test_sign_changes_count_a_sawtooth_and_ignore_noise():
    t = np.linspace(0.0, 1.0, 1001)
    assert sign_changes(np.sign(np.sin(2 * np.pi * 10 * t)), HYSTERESIS) == 19
    assert sign_changes(0.05 * np.sin(2 * np.pi * 50 * t), HYSTERESIS) == 0
    assert sign_changes(np.array([-1.0, 0.0, 0.05, 1.0, 0.5, -0.2, 1.0]), HYSTERESIS) == 3


@pytest.mark.parametrize("name", FEASIBLE)
def test_accelerations_do_not_chatter(name):
    result = solved(name)
    trajectory = result.trajectory
    limits = joint_limits(result.scenario)[1]
    rates = [sign_changes(trajectory.qdd[:, j] / limits[j], HYSTERESIS) / trajectory.duration for j in range(4)]
    assert max(rates) <= MOST_CHANGES_PER_SECOND, (result.method, rates)


@pytest.mark.parametrize("name", FEASIBLE)
def test_arms_wait_at_rest_or_keep_moving(name):
    result = solved(name)
    trajectory = result.trajectory
    speed = np.abs(np.gradient(trajectory.s, trajectory.t, axis=0))
    creeping = (speed > AT_REST) & (speed < CREEPING * speed.max(axis=0))
    seconds = creeping.sum(axis=0) * trajectory.dt
    assert seconds.max() <= MOST_CREEPING, (result.method, seconds)
