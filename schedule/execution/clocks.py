"""Each arm's plan as a re-timeable law: how fast a replayed arm's clock rate may change within its joint limits.

A replayed arm runs its planned path law on a clock of its own
(:class:`Clocks`); :func:`~coordchart.schedule.execution.replay.replay`
steps every run's clocks at once, reading each step's budget from a
:class:`ClockWindow`, and brakes toward a wait point under its
:meth:`Clocks.stopping_curves`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from ...chart.cell import Cell
from ...chart.scenario import Scenario
from ...chart.types import FloatArray
from ..model.motion import Motion, joint_motion
from .margin import PlanTable

#: Simulation step of :func:`~coordchart.schedule.execution.replay.replay`, s.
REPLAY_STEP = 1e-3
#: Share of each joint acceleration limit a replayed arm's clock changes use (room for the plan's change within a step).
CLOCK_SHARE = 0.98
#: Share of each limit the stopping curves assume, below :data:`CLOCK_SHARE` so the arm can always brake under them.
CURVE_SHARE = 0.9
#: A clock rate below this is at rest.
RESTING = 1e-12


@dataclass(frozen=True)
class Clocks:
    """Each arm's plan as a re-timeable law: how fast its clock rate may change within its joint limits.

    A replayed arm runs its planned path law on its own clock: ``s = s_i(theta)``
    with ``dtheta/dt = c`` in ``[0, 1]``. Its joints then move with
    ``qd = c v(theta)`` and ``qdd = c^2 a(theta) + v(theta) dc/dt``, ``v`` and ``a``
    the planned joint rates and accelerations. The plan keeps ``|a_j| <= A_j``
    and ``c <= 1``, so ``|qd_j| <= V_j`` always, and ``|qdd_j| <= A_j`` holds
    whenever ``-(A_j + c^2 a_j sgn v_j) / |v_j| <= dc/dt <= (A_j - c^2 a_j sgn v_j) / |v_j|``,
    an interval that always holds 0: stopping, waiting and restarting are time
    scalings of the arm's own planned law that keep every joint within its limits.

    Parameters
    ----------
    table : PlanTable
    velocity, acceleration : ndarray, shape (K, N, 2)
        The plan's joint rates (rad/s) and accelerations (rad/s^2) at the table times (index, arm, joint).
    speed : ndarray, shape (K, N, 2)
        Largest ``|v_j|`` over the plan times one replay step may cover from
        each table time (index, arm, joint), rad/s.
    push, pull : ndarray, shape (K, N, 2)
        Largest and least ``a_j sgn v_j`` over the same window, rad/s^2.
    limit : ndarray, shape (N, 2)
        Acceleration limit of arm, joint, rad/s^2.
    rest_end : ndarray of int, shape (K, N)
        Table index at which the plan leaves the position it has at each index.
    """

    table: PlanTable
    velocity: FloatArray
    acceleration: FloatArray
    speed: FloatArray
    push: FloatArray
    pull: FloatArray
    limit: FloatArray
    rest_end: NDArray[np.int_]

    @classmethod
    def of(cls, scenario: Scenario | Cell, motion: Motion, step: float = REPLAY_STEP) -> Clocks:
        table = PlanTable.of(motion)
        arms = len(scenario.robots)
        _, v, a = joint_motion(scenario, table.s, table.sd, table.sdd)
        v, a = v.reshape(-1, arms, 2), a.reshape(-1, arms, 2)
        speed, push, pull = _interval_extremes(scenario, motion, table, np.abs(v), a * np.sign(v))
        # One replay step advances a clock by at most one step of plan time (c <= 1): the window ahead.
        width = int(np.ceil(step / (table.t[1] - table.t[0]))) + 2
        speed, push, pull = _ahead(speed, width, np.max), _ahead(push, width, np.max), _ahead(pull, width, np.min)
        limit = np.array([np.asarray(robot.arm.acceleration_limit, dtype=float) for robot in scenario.robots])
        return cls(table, v, a, np.maximum(speed, 1e-12), push, pull, limit, _rest_ends(table.s))

    def joint_rates(self, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The plan's joint rates and accelerations at each arm's plan time ``theta`` (m, N), each (m, 2 N)."""
        read = [
            np.column_stack(
                [np.interp(theta[:, i], self.table.t, values[:, i, j]) for i in range(len(self.limit)) for j in (0, 1)]
            )
            for values in (self.velocity, self.acceleration)
        ]
        return read[0], read[1]

    def window(self, k: NDArray[np.int_]) -> ClockWindow:
        """The budget of the steps from table indices ``k`` (n, N), read once for every rate tried at them."""
        arms = len(self.limit)
        # One index into the (index, arm) rows, rather than an index array per axis: the same rows, gathered faster.
        read = self._budget_rows[(k * arms + np.arange(arms)).ravel()].reshape(*k.shape, 3, 2)
        return ClockWindow(read[..., 0, :], read[..., 1, :], read[..., 2, :], self.limit)

    @cached_property
    def _budget_rows(self) -> FloatArray:
        """``speed``, ``push`` and ``pull`` side by side, one row per (index, arm): shape (K N, 3, 2)."""
        return np.stack([self.speed, self.push, self.pull], axis=2).reshape(-1, 3, 2)

    def stopping_curves(self, arm: int, stops: NDArray[np.int_], share: float = CURVE_SHARE) -> FloatArray:
        """Fastest clock rate at each table index from which arm ``arm`` stops by each index of ``stops`` (h,),
        shape (h, K).

        Integrated backward from rest: ``d(c^2)/dtheta = -2 D`` with ``D`` the
        braking :meth:`ClockWindow.rate_change` allows at ``share`` of the
        limits, the least at a step's two rates and two ends, so the curve
        errs on the slow side. ``inf`` where it exceeds 1 (the clock never runs
        faster), 0 beyond the stop. The curves of one arm are integrated side by
        side, each from its own stop.
        """
        dt = float(self.table.t[1] - self.table.t[0])
        stops = np.asarray(stops, dtype=int)
        indices = np.arange(len(self.table.t))
        curves = np.where(indices[None, :] < stops[:, None], np.inf, 0.0)
        last = len(indices) - 1
        limit, speed, pull = share * self.limit[arm], self.speed[:, arm], self.pull[:, arm]

        def brake(k: int, rate: FloatArray) -> FloatArray:
            squared = (rate * rate)[:, None]
            now, then = ((limit + squared * pull[e]) / speed[e] for e in (k, min(k + 1, last)))
            return np.minimum(_least_joint(now), _least_joint(then))

        rate = np.zeros(len(stops))
        running = np.ones(len(stops), dtype=bool)
        for k in range(int(stops.max(initial=0)) - 1, -1, -1):
            moving = np.flatnonzero(running & (k < stops))
            if not moving.size:
                continue
            now = rate[moving]
            braking = brake(k, now)
            guess = (now * now + 2.0 * np.maximum(braking, 0.0) * dt) ** 0.5
            # D moves with c^2 either way (the sign of a_j sgn v_j): the lesser at the step's two rates.
            now = (now * now + 2.0 * np.maximum(np.minimum(braking, brake(k, guess)), 0.0) * dt) ** 0.5
            rate[moving] = now
            over = now > 1.0
            running[moving[over]] = False
            curves[moving[~over], k] = now[~over]
        return curves


@dataclass(frozen=True)
class ClockWindow:
    """How fast each run's clock rate may change over the step ahead, read at its table indices.

    Parameters
    ----------
    speed, push, pull : ndarray, shape (n, N, 2)
        :class:`Clocks`' extremes at each run's index (run, arm, joint).
    limit : ndarray, shape (N, 2)
        Acceleration limit of arm, joint, rad/s^2.
    """

    speed: FloatArray
    push: FloatArray
    pull: FloatArray
    limit: FloatArray

    def rate_change(self, c: FloatArray, share: float) -> tuple[FloatArray, FloatArray]:
        """Least and largest ``dc/dt`` (1/s^2) at clock rates ``c`` (n, N), each (n, N).

        Within ``share`` of every joint's limit over the window ahead; the least is <= 0 <= the largest.
        """
        limit, c2 = share * self.limit[None, :, :], (c * c)[..., None]
        low = -_least_joint((limit + c2 * self.pull) / self.speed)
        high = _least_joint((limit - c2 * self.push) / self.speed)
        return np.minimum(low, 0.0), np.maximum(high, 0.0)

    def fastest_next_rate(self, c: FloatArray, step: float, share: float) -> FloatArray:
        """Largest rate (n, N) one step of constant ``dc/dt`` can reach from ``c`` within ``share`` of the limits.

        The rise ``dc/dt = (x - c) / step`` must stay under the bound at the
        rate reached, ``(L_j - x^2 p_j) / |v_j|`` for every joint whose plan
        pushes (``p_j = a_j sgn v_j > 0``; the others allow more as ``c``
        grows): the positive root of ``(p_j / |v_j|) x^2 + x / step = c / step + L_j / |v_j|``.
        """
        limit = share * self.limit[None, :, :]
        gain = np.maximum(self.push, 0.0) / self.speed
        total = c[..., None] / step + limit / self.speed
        root = 2.0 * total / (1.0 / step + np.sqrt(1.0 / step**2 + 4.0 * gain * total))
        return _least_joint(root)


def _least_joint(values: FloatArray) -> FloatArray:
    """The lesser of an arm's two joints' values (..., 2): a reduction over two elements, written out."""
    return np.minimum(values[..., 0], values[..., 1])


#: Plan time either side of a knot at which :func:`_interval_extremes` reads the plan, s.
KNOT_SIDE = 1e-9


def _interval_extremes(
    scenario: Scenario | Cell, motion: Motion, table: PlanTable, speed: FloatArray, signed: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Largest ``|v_j|``, largest and least ``a_j sgn v_j`` over each table time and the interval after it.

    ``speed`` and ``signed`` are the values at the table times (K, N, 2). A
    stretch of the plan between two of its knots may be shorter than the
    table step (a short burst at the full acceleration limit on a finely
    timed curve: 66 us on the corridor), so the plan is also read just
    either side of every knot (its ``knot_times()``) and halfway between
    neighbouring knots, and each reading counts for the interval it falls in.
    """
    knots = np.unique(np.clip(motion.knot_times(), 0.0, motion.duration))
    times = np.concatenate([knots - KNOT_SIDE, knots + KNOT_SIDE, 0.5 * (knots[1:] + knots[:-1])])
    times = np.clip(times, 0.0, motion.duration)
    _, v, a = joint_motion(scenario, *motion.progress(times))
    v, a = v.reshape(len(times), -1, 2), a.reshape(len(times), -1, 2)
    spacing = table.t[1] - table.t[0]
    k = np.clip(np.floor(times / spacing).astype(int), 0, len(table.t) - 1)
    speed, push, pull, read = speed.copy(), signed.copy(), signed.copy(), a * np.sign(v)
    np.maximum.at(speed, k, np.abs(v))
    np.maximum.at(push, k, read)
    np.minimum.at(pull, k, read)
    return speed, push, pull


def _ahead(values: FloatArray, width: int, reduce: Callable[..., FloatArray]) -> FloatArray:
    """``reduce`` of ``values`` (K, ...) over indices ``k .. k + width - 1`` (the last value repeated past the end)."""
    padded = np.concatenate([values, np.repeat(values[-1:], width - 1, axis=0)])
    return reduce(np.stack([padded[j : j + len(values)] for j in range(width)]), axis=0)


def _rest_ends(s: FloatArray) -> NDArray[np.int_]:
    """Per table index and arm, the first index at or after it where the plan has moved on from its position."""
    moves = np.vstack([s[1:] > s[:-1], np.ones((1, s.shape[1]), dtype=bool)])
    index = np.where(moves, np.arange(len(s))[:, None], len(s) - 1)
    return np.minimum.accumulate(index[::-1], axis=0)[::-1]
