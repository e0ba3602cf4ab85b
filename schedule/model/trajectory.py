"""Sampled joint trajectories, and sampling a motion onto a uniform time grid.

The exported trajectory is the plan stretched by less than one step so that
its last row falls on the grid: the plan is the same at every ``dt``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...chart.cell import Cell
from ...chart.scenario import Scenario
from ...chart.types import FloatArray
from .motion import Motion, joint_motion
from .sampling import TIME_DECIMALS


@dataclass(frozen=True)
class Trajectory:
    """Joint trajectories of both arms sampled uniformly in time.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Times, s, step ``dt`` from 0; ``t[-1]`` is the duration.
    s : ndarray, shape (n, 2)
        Normalized travelled distance of each arm.
    q, qd, qdd : ndarray, shape (n, 4)
        ``(robot1_q1, robot1_q2, robot2_q1, robot2_q2)`` in rad, rad/s, rad/s^2.
    """

    t: FloatArray
    s: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray

    @property
    def duration(self) -> float:
        """Last sample time, s."""
        return float(self.t[-1])

    @property
    def dt(self) -> float:
        """Sample step, s."""
        return float(self.t[1] - self.t[0])


def sample_times(duration: float, dt: float) -> FloatArray:
    """The sample times of a motion of ``duration`` (s) at ``dt``: the least whole number of steps that holds it.

    Times are the floats nearest to the decimals ``k * dt`` (to 1e-12 s), so the last one reads as the duration
    ``summary.json`` reports, not as the product's round-off next to it.
    """
    steps = max(int(np.ceil(duration / dt - 1e-9)), 1)
    return np.round(np.arange(steps + 1, dtype=float) * dt, TIME_DECIMALS)


def sample(scenario: Scenario | Cell, motion: Motion, dt: float) -> tuple[Trajectory, Motion]:
    """Sample a coordination (of a two-arm scenario or a cell) every ``dt`` seconds, ending exactly at its duration.

    The motion is first slowed by the least factor >= 1 that makes its
    duration a whole number of steps (so it lasts at most one step longer),
    the last row falls on the grid, and the limits hold all the more.

    Returns
    -------
    Trajectory, Motion
        The samples and the (slightly slowed) motion they were taken from.
    """
    t = sample_times(motion.duration, dt)
    motion = motion.scaled(float(t[-1]) / motion.duration)
    # The scaled duration may be an ulp off t[-1]: the last row is taken at the motion's own end, at rest.
    s, sd, sdd = motion.progress(np.append(t[:-1], motion.duration))
    s[0], s[-1] = 0.0, 1.0
    return Trajectory(t, s, *joint_motion(scenario, s, sd, sdd)), motion
