"""Coordinations of the arms: how far each arm has travelled along its path at every time.

A coordination tells, for every time, ``s_i(t)`` with its first two time
derivatives. :class:`Motion` is the protocol every kind follows:

- :class:`IndependentMotion`: each arm on its own time law (the baselines:
  delays, interlocks, sequences);
- :class:`CurveMotion`: one time law ``sigma(t)`` along a monotone curve
  ``(s1(sigma), s2(sigma))`` of the chart (synchronized, searched and NLP
  schedules);
- :class:`ClockedMotion`: a coordination re-timed arm by arm (replays and
  handshake plans).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import numpy as np

from ...chart.cell import Cell
from ...chart.scenario import Scenario
from ...chart.types import FloatArray
from .curves import MonotoneCurve, QuadraticCurve
from .timelaw import ArmLaw, TimeLaw


class Motion(Protocol):
    """A coordination: how far each arm has travelled along its path at every time.

    Every kind (:class:`IndependentMotion`, :class:`CurveMotion`,
    :class:`ClockedMotion`, the jerk-limited retiming) answers the same four
    questions, and nothing else is asked of it by the planner, the verifier
    or the exporters.
    """

    @property
    def duration(self) -> float:
        """Time until every arm rests at ``s = 1``, s."""
        ...

    def progress(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s``, ``ds/dt`` and ``d2s/dt2`` of every arm at ``times`` (shape (n,)), each shape (n, arms)."""
        ...

    def knot_times(self) -> FloatArray:
        """Times where the motion's pieces join, s (between two of them ``d2s/dt2`` is smooth)."""
        ...

    def scaled(self, factor: float) -> Motion:
        """The same motion slowed uniformly by ``factor`` about t = 0."""
        ...


@dataclass(frozen=True)
class IndependentMotion:
    """Each arm follows its own time law of ``s``.

    Parameters
    ----------
    laws : tuple of ArmLaw
        ``s1(t)``, ``s2(t)`` (and on, in a cell of more arms); each starts at rest at 0 and ends at rest at 1.
    """

    laws: tuple[ArmLaw, ...]

    @property
    def duration(self) -> float:
        """Time until both arms rest at ``s = 1``, s."""
        return max(law.end for law in self.laws)

    def progress(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s``, ``ds/dt``, ``d2s/dt2`` at ``times`` (shape (n,)), each shape (n, arms)."""
        parts = [law.evaluate(times) for law in self.laws]
        return tuple(np.stack([p[i] for p in parts], axis=1) for i in range(3))  # type: ignore[return-value]

    def knot_times(self) -> FloatArray:
        """Times where the motion's pieces join, s (between two of them ``d2s/dt2`` is smooth)."""
        return np.concatenate([law.t for law in self.laws])

    def scaled(self, factor: float) -> IndependentMotion:
        """Every arm slowed uniformly by ``factor`` about t = 0."""
        return IndependentMotion(tuple(law.scaled(factor) for law in self.laws))

    def pair(self, i: int, j: int) -> IndependentMotion:
        """Arms ``i`` and ``j`` (from 0) as a two-arm motion."""
        return IndependentMotion((self.laws[i], self.laws[j]))


@dataclass(frozen=True)
class CurveMotion:
    """Every arm along one monotone curve, timed by one law ``sigma(t)``.

    Parameters
    ----------
    curve : MonotoneCurve or QuadraticCurve
        Two columns (the chart's), or one per arm of a cell.
    law : TimeLaw
        ``sigma(t)`` from 0 to 1, at rest at both ends.
    """

    curve: MonotoneCurve | QuadraticCurve
    law: TimeLaw

    @property
    def duration(self) -> float:
        """Time until both arms rest at ``s = 1``, s."""
        return self.law.end

    def progress(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s``, ``ds/dt``, ``d2s/dt2`` at ``times`` (shape (n,)), each shape (n, arms)."""
        sigma, rate, accel = self.law.evaluate(times)
        s, ds, dds = self.curve.evaluate(sigma)
        return s, ds * rate[:, None], dds * rate[:, None] ** 2 + ds * accel[:, None]

    def knot_times(self) -> FloatArray:
        """Times where the motion's pieces join, s: the law's knots and where it passes the curve's."""
        return np.concatenate([self.law.t, np.interp(self.curve.sigma, self.law.x, self.law.t)])

    def scaled(self, factor: float) -> CurveMotion:
        """Slowed uniformly by ``factor`` about t = 0."""
        return CurveMotion(self.curve, self.law.scaled(factor))

    def pair(self, i: int, j: int) -> CurveMotion:
        """Arms ``i`` and ``j`` (from 0) as a two-arm motion on the curve's two columns."""
        curve = self.curve
        assert isinstance(curve, QuadraticCurve), "only a cell's curves have more than two columns"
        return CurveMotion(QuadraticCurve(curve.sigma, curve.points[:, [i, j]], curve.slopes[:, [i, j]]), self.law)

    @property
    def laws(self) -> tuple[CurveArmLaw, ...]:
        """Each arm's own ``s_k(t)`` on the curve, as the arm-by-arm readers (handshakes, start times) take it."""
        return tuple(CurveArmLaw(self, k) for k in range(self.curve.points.shape[1]))


@dataclass(frozen=True)
class CurveArmLaw:
    """One arm's progress along a :class:`CurveMotion`, read as an :class:`~coordchart.schedule.model.timelaw.ArmLaw`.

    Parameters
    ----------
    motion : CurveMotion
    arm : int
        Its column, from 0.
    """

    motion: CurveMotion
    arm: int

    @property
    def t(self) -> FloatArray:
        """Knot times, s: where the law's or the curve's pieces join."""
        return np.unique(self.motion.knot_times())

    @property
    def start(self) -> float:
        """Last time the arm is still at s = 0 (the curve's last knot before its column rises), s."""
        points, sigma = self.motion.curve.points[:, self.arm], self.motion.curve.sigma
        return self.motion.law.time_at(float(sigma[max(int(np.argmax(points > 0.0)) - 1, 0)]))

    @property
    def end(self) -> float:
        """When it reaches s = 1, s."""
        return self.time_at(1.0)

    @property
    def duration(self) -> float:
        """``end - start``, s."""
        return self.end - self.start

    def evaluate(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s``, ``ds/dt``, ``d2s/dt2`` at ``times`` (shape (m,)), each shape (m,)."""
        s, rate, accel = self.motion.progress(times)
        return s[:, self.arm], rate[:, self.arm], accel[:, self.arm]

    def time_at(self, x: float) -> float:
        """First time ``s`` reaches ``x`` (clipped to [0, 1]), s (:meth:`times_at` of one)."""
        return float(self.times_at(np.array([x], dtype=float))[0])

    def times_at(self, xs: FloatArray) -> FloatArray:
        """First time ``s`` reaches each of ``xs`` (shape (m,), clipped to [0, 1]), s: where on the curve, then
        when."""
        xs = np.asarray(xs, dtype=float)
        times = self.motion.law.times_at(self._column.times_at(np.minimum(xs, 1.0)))
        return np.where(xs <= 0.0, self.start, times)

    @cached_property
    def _column(self) -> TimeLaw:
        """The arm's column of the curve as a law of ``sigma``: a C1 quadratic curve is exactly one (its slopes
        the rates), so :meth:`TimeLaw.time_at` finds where the column reaches a level."""
        curve = self.motion.curve
        assert isinstance(curve, QuadraticCurve), "arrival times are read on the NLP's curves"
        return TimeLaw(curve.sigma, curve.points[:, self.arm], curve.slopes[:, self.arm])

    def delayed(self, delay: float) -> CurveArmLaw:
        """The same arm ``delay`` s later (its whole motion delayed)."""
        return CurveArmLaw(CurveMotion(self.motion.curve, self.motion.law.delayed(delay)), self.arm)

    def scaled(self, factor: float) -> CurveArmLaw:
        """Slowed uniformly by ``factor`` about t = 0."""
        return CurveArmLaw(self.motion.scaled(factor), self.arm)


@dataclass(frozen=True)
class ClockedMotion:
    """A coordination re-timed arm by arm: arm ``i`` is where ``base`` has it at plan time ``theta_i(t)``.

    Over step ``k`` (``k step <= t < (k + 1) step``) each clock's rate
    changes linearly, from ``rate[k]`` to ``rate[k + 1]``, so ``theta`` is
    quadratic there and starts the step at ``theta[k]`` (a clock may jump
    ahead at a step's start only while its arm rests, which leaves ``s``
    continuous, and a clock held at ``theta[k + 1]`` within the step stays
    there, its arm at rest). Then ``ds/dt = c v(theta)`` and
    ``d2s/dt2 = c^2 a(theta) + v(theta) dc/dt`` with ``v``, ``a`` the plan's.

    Parameters
    ----------
    base : Motion
    step : float
        s.
    theta, rate : ndarray, shape (m, 2)
        Each arm's clock, s, and its rate, at the step starts.
    duration : float
        Time until both arms rest at ``s = 1``, s; from then on both are at ``base``'s end.
    """

    base: Motion
    step: float
    theta: FloatArray
    rate: FloatArray
    duration: float

    def progress(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s``, ``ds/dt``, ``d2s/dt2`` at ``times`` (shape (n,)), each shape (n, 2)."""
        times = np.asarray(times, dtype=float)
        k = np.clip(np.floor(times / self.step).astype(int), 0, len(self.theta) - 1)
        after = np.minimum(k + 1, len(self.theta) - 1)
        into = (times - k * self.step)[:, None]
        change = (self.rate[after] - self.rate[k]) / self.step
        rate = self.rate[k] + change * into
        theta = self.theta[k] + self.rate[k] * into + 0.5 * change * into**2
        # A clock held at a wait point inside a planned rest (the replay's clamp) stops there: its arm is
        # at rest, whatever its rate.
        held = (self.theta[after] < self.theta[k] + 0.5 * (self.rate[k] + self.rate[after]) * self.step - 1e-12) & (
            theta >= self.theta[after]
        )
        theta = np.where(held, self.theta[after], theta)
        rate, change = np.where(held, 0.0, rate), np.where(held, 0.0, change)
        theta = np.clip(theta, 0.0, self.base.duration)
        # From its duration on both arms are at the plan's end, at rest (the last step may stop short of it
        # by rounding, or by the 1e-9 of s within which a replay counts an arm arrived).
        theta[times >= self.duration] = self.base.duration
        parts = [self.base.progress(theta[:, i]) for i in range(2)]
        s, sd, sdd = (np.column_stack([parts[0][j][:, 0], parts[1][j][:, 1]]) for j in range(3))
        return s, sd * rate, sdd * rate**2 + sd * change

    def knot_times(self) -> FloatArray:
        """Times where the motion's pieces join, s: the clock steps, and where each clock reaches a knot of ``base``.

        The latter are read between the steps' clock values (to within
        ``dc/dt step^2 / 8`` of plan time).
        """
        steps = np.arange(len(self.theta)) * self.step
        base = self.base.knot_times()
        reached = [np.interp(base, self.theta[:, i], steps) for i in range(2)]
        return np.concatenate([steps, *reached])

    def scaled(self, factor: float) -> ClockedMotion:
        """Slowed uniformly by ``factor`` about t = 0 (the clocks run ``factor`` times slower)."""
        return ClockedMotion(self.base, self.step * factor, self.theta, self.rate / factor, self.duration * factor)


def joint_limits(scenario: Scenario | Cell) -> tuple[FloatArray, FloatArray]:
    """Velocity and acceleration limits of every joint (robot 1's two, then robot 2's, ...), each shape (2 N,)."""
    return tuple(  # type: ignore[return-value]
        np.concatenate([np.asarray(getattr(robot.arm, key), dtype=float) for robot in scenario.robots])
        for key in ("velocity_limit", "acceleration_limit")
    )


def joint_motion(
    scenario: Scenario | Cell, s: FloatArray, sd: FloatArray, sdd: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Joint positions, velocities and accelerations of every arm from their path progress.

    Parameters
    ----------
    scenario : Scenario or Cell
        Its robots, in order.
    s, sd, sdd : ndarray, shape (n, N)
        ``s``, ``ds/dt`` and ``d2s/dt2`` of each arm.

    Returns
    -------
    q, qd, qdd : ndarray, shape (n, 2 N)
        rad, rad/s, rad/s^2 (chain rule through the exact joint paths), robot by robot.
    """
    q, qd, qdd = [], [], []
    for i, robot in enumerate(scenario.robots):
        qi, dqi, ddqi = robot.evaluate(s[:, i])
        q.append(qi)
        qd.append(dqi * sd[:, i : i + 1])
        qdd.append(ddqi * sd[:, i : i + 1] ** 2 + dqi * sdd[:, i : i + 1])
    return np.hstack(q), np.hstack(qd), np.hstack(qdd)
