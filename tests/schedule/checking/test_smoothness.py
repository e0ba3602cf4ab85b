"""Exported joint accelerations have no needles: no excursion shorter than 5 ms above 20 % of the limit.

A controller tracks a short spike in the commanded acceleration as jerk. The
plans' own bang-bang switches are steps (the acceleration moves to a new level
and stays there), which the count leaves alone.
"""

from __future__ import annotations

import numpy as np
import pytest
from coordchart.schedule.model.motion import joint_limits
from coordchart.schedule.model.trajectory import sample
from support.cells import FEASIBLE, solved

#: Longest excursion that counts as a needle, s, and the least departure, share of the limit.
NEEDLE_WIDTH = 0.005
NEEDLE_HEIGHT = 0.2


def needles(t: np.ndarray, qdd: np.ndarray, limits: np.ndarray) -> list[tuple[int, float, float]]:
    """Excursions of ``qdd`` (n, dof) that leave a level by more than the height and come back within the width.

    Returns
    -------
    list of (joint, start time s, width s)
    """
    found = []
    steps = round(float(NEEDLE_WIDTH / (t[1] - t[0])))
    for joint in range(qdd.shape[1]):
        share = qdd[:, joint] / limits[joint]
        leaves = np.flatnonzero(np.abs(np.diff(share)) > NEEDLE_HEIGHT)
        for k in leaves:
            back = [
                m for m in range(k + 1, min(k + steps, len(share) - 1)) if abs(share[m + 1] - share[k]) < NEEDLE_HEIGHT
            ]
            excursion = np.abs(share[k + 1 : back[0] + 1] - share[k]) if back else np.array([])
            if back and excursion.max() > NEEDLE_HEIGHT:
                found.append((joint, float(t[k]), float(t[back[0] + 1] - t[k])))
    return found


def test_the_count_finds_a_needle_and_passes_a_step():
    t = np.arange(0.0, 0.1, 0.001)
    step = np.where(t < 0.05, 0.9, -0.9)[:, None]
    needle = step.copy()
    needle[20:22] = -0.1  # 2 ms at 1.0 of the limit away from the level around it
    wide = step.copy()
    wide[20:30] = -0.1  # 10 ms: a plateau, not a needle
    limits = np.array([1.0])
    assert needles(t, step, limits) == []
    assert needles(t, wide, limits) == []
    assert [(joint, round(start, 3), round(width, 3)) for joint, start, width in needles(t, needle, limits)] == [
        (0, 0.019, 0.003)
    ]


@pytest.mark.slow
@pytest.mark.parametrize("name", FEASIBLE)
def test_exported_accelerations_have_no_needles(name):
    result = solved(name)
    limits = joint_limits(result.scenario)[1]
    trajectory, _ = sample(result.scenario, result.best.motion, 0.001)
    assert needles(trajectory.t, trajectory.qdd, limits) == []
