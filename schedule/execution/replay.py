"""Replay: the arms of a cell under injected timing faults, timed or with handshakes, within their joint limits.

Handshakes cannot be free on time for a minimum-time plan. A waiting arm
knows only whether the other arm has passed its position, so it cannot tell
"on time" from "paused for good just short of it", and must be able to stop
before the obstacle in both. Where the plan runs the following arm closer to
a chart obstacle than its stopping distance (a minimum-time plan does at its
critical passages: its timing margin is a few microseconds), it must brake on
time too. :func:`replay` measures what that braking costs.

Replayed arms stay within their joint limits: each runs its planned law on
its own clock, whose rate changes only as fast as the limits allow
(:class:`Clocks`).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...chart.cell import Cell
from ...chart.scenario import Scenario
from ...chart.types import FloatArray
from ..model.motion import Motion, joint_motion
from ..model.trajectory import Trajectory
from .handshakes import Handshake
from .margin import PlanTable

#: Simulation step of :func:`replay`, s.
REPLAY_STEP = 1e-3


@dataclass(frozen=True)
class Faults:
    """Timing faults of ``n`` runs, each of the ``N`` arms independently.

    Parameters
    ----------
    delay : ndarray, shape (n, N)
        Late start of each arm, s (>= 0).
    share : ndarray, shape (n, N)
        Share of its planned speed each arm runs at, in (0, 1].
    pauses : ndarray, shape (n, N, m, 2)
        Start (time since the cycle began) and length of up to ``m`` pauses per arm, s;
        in a pause an arm brakes to rest within its limits and stays there (see :func:`replay`).
    """

    delay: FloatArray
    share: FloatArray
    pauses: FloatArray

    @classmethod
    def none(cls, n: int = 1, arms: int = 2) -> Faults:
        """``n`` runs of ``arms`` arms exactly on time."""
        return cls(np.zeros((n, arms)), np.ones((n, arms)), np.zeros((n, arms, 0, 2)))

    @classmethod
    def late(cls, arm: int, delays: FloatArray, arms: int = 2) -> Faults:
        """One run per delay in ``delays`` (shape (n,), s), arm ``arm`` (from 0) starting that late."""
        delays = np.atleast_1d(np.asarray(delays, dtype=float))
        faults = cls.none(len(delays), arms)
        faults.delay[:, arm] = delays
        return faults

    @classmethod
    def random(
        cls,
        rng: np.random.Generator,
        n: int,
        horizon: float,
        delay: float = 0.3,
        pause: float = 0.2,
        slowest: float = 0.5,
        arms: int = 2,
    ) -> Faults:
        """``n`` random draws for ``arms`` arms, each fault present with probability 1/2 per arm.

        Faults: late by up to ``delay`` s; two pauses of up to ``pause`` s each
        at random times within ``horizon`` s; a share of speed down to ``slowest``.
        """
        present = rng.random((n, arms, 3)) < 0.5
        delays = np.where(present[..., 0], rng.uniform(0.0, delay, (n, arms)), 0.0)
        shares = np.where(present[..., 1], rng.uniform(slowest, 1.0, (n, arms)), 1.0)
        starts = rng.uniform(0.0, horizon, (n, arms, 2))
        lengths = np.where(present[..., 2:3], rng.uniform(0.0, pause, (n, arms, 2)), 0.0)
        return cls(delays, shares, np.stack([starts, lengths], axis=-1))

    @property
    def runs(self) -> int:
        """Number of runs ``n``."""
        return len(self.delay)

    def rate(self, t: float) -> FloatArray:
        """Plan-clock rate of each arm at time ``t``: 0 before its start and in a pause, else its share, (n, N)."""
        starts, lengths = self.pauses[..., 0], self.pauses[..., 1]
        paused = ((t >= starts) & (t < starts + lengths)).any(axis=-1)
        return np.where((t >= self.delay) & ~paused, self.share, 0.0)

    def lost_time(self) -> FloatArray:
        """Most time the faults can cost an arm before it has run its plan once, per run, s (n,)."""
        return (self.delay + self.pauses[..., 1].sum(axis=-1)).max(axis=1)


@dataclass(frozen=True)
class Replay:
    """Runs of :func:`replay`.

    Parameters
    ----------
    t : ndarray, shape (m,)
        Simulation times, s, step :data:`REPLAY_STEP`.
    s : ndarray, shape (m, n, N)
        Each arm's progress in each run.
    theta, rate : ndarray, shape (m, n, N)
        Each arm's plan clock (the plan time it has reached, s) and its rate ``dtheta/dt``; over each step the
        rate changes linearly (:class:`Clocks`).
    clocks : Clocks
        The plan the runs re-timed.
    min_clearance : ndarray, shape (n,)
        Least distance between link surfaces in each run, length unit (exact geometry at every other step).
    cycle_time : ndarray, shape (n,)
        Time until every arm is at rest at s = 1, s (``inf``: not within the horizon).
    waits : ndarray, shape (n, N)
        Time each arm stood still at a handshake, s.
    stops : ndarray of int, shape (n, N)
        How often each arm came to rest at a handshake.
    """

    t: FloatArray
    s: FloatArray
    theta: FloatArray
    rate: FloatArray
    clocks: Clocks
    min_clearance: FloatArray
    cycle_time: FloatArray
    waits: FloatArray
    stops: NDArray[np.int_]

    def trajectory(self, scenario: Scenario | Cell, run: int = 0) -> Trajectory:
        """Run ``run`` as a joint trajectory (the ``trajectory.csv`` columns), up to its cycle time.

        Joint rates are the plan's at each arm's clock, ``qd = c v(theta)`` and
        ``qdd = c^2 a(theta) + v(theta) dc/dt`` (:class:`Clocks`), with ``v`` and
        ``a`` read between the plan's table times: where the plan's acceleration
        jumps (a path joint) that mixes two values within the limits, never one
        side's path acceleration with the other side's curvature.
        """
        end = (
            int(np.searchsorted(self.t, self.cycle_time[run] - 1e-12)) + 1
            if np.isfinite(self.cycle_time[run])
            else len(self.t)
        )
        t, s, theta, c = self.t[:end], self.s[:end, run], self.theta[:end, run], self.rate[:end, run]
        s = np.where(s >= 1.0 - DONE, 1.0, s)  # arrived: exactly at the goal, as trajectory.csv promises
        step = float(self.t[1] - self.t[0]) if len(self.t) > 1 else 1.0
        # Each sample carries the rate change of the step that reached it.
        change = np.vstack([np.zeros((1, c.shape[1])), np.diff(c, axis=0) / step])
        v, a = self.clocks.joint_rates(theta)
        c, change = np.repeat(c, 2, axis=1), np.repeat(change, 2, axis=1)
        q = np.hstack([robot.positions(s[:, i]) for i, robot in enumerate(scenario.robots)])
        return Trajectory(t, s, q, c * v, c * c * a + v * change)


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
        rows = (k * arms + np.arange(arms)).ravel()
        speed, push, pull = (
            values.reshape(-1, 2)[rows].reshape(*k.shape, 2) for values in (self.speed, self.push, self.pull)
        )
        return ClockWindow(speed, push, pull, self.limit)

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
            moving = running & (k < stops)
            if not moving.any():
                continue
            now = rate[moving]
            guess = (now * now + 2.0 * np.maximum(brake(k, now), 0.0) * dt) ** 0.5
            # D moves with c^2 either way (the sign of a_j sgn v_j): the lesser at the step's two rates.
            now = (now * now + 2.0 * np.maximum(np.minimum(brake(k, now), brake(k, guess)), 0.0) * dt) ** 0.5
            rate[moving] = now
            over = np.flatnonzero(moving)[now > 1.0]
            running[over] = False
            kept = np.flatnonzero(moving)[now <= 1.0]
            curves[kept, k] = now[now <= 1.0]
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


def replay(
    scenario: Scenario | Cell,
    motion: Motion,
    faults: Faults,
    conditions: list[Handshake] | None = None,
    step: float = REPLAY_STEP,
    curve_share: float = CURVE_SHARE,
    clock_share: float = CLOCK_SHARE,
    pairs: Sequence[tuple[int, int]] | None = None,
) -> Replay:
    """Run the arms under timing faults, timed (``conditions=None``) or with handshakes, all runs at once.

    Each arm runs its planned law on its own clock (:class:`Clocks`), whose
    rate ``c`` follows the fault's target (0 before a late start and in a
    pause, its share of speed otherwise) as fast as the arm's joint limits let
    it: a pause brakes the arm to rest within its limits and restarts it the
    same way. With handshakes an arm also keeps ``c`` under the stopping curve
    of the nearest wait point ahead whose condition is unmet, so it can always
    stop there (braking at ``curve_share`` of its limits); it never passes one. Clock rates change within
    ``clock_share`` of the limits. An arm with handshakes that has fallen
    behind the cell's clock skips what it needs of a planned rest (the
    conditions keep it safe whatever its timing); timed arms never do.
    The clearance is measured between the arms of ``pairs`` (indices from 0;
    default: every pair).

    Returns
    -------
    Replay
    """
    clocks = Clocks.of(scenario, motion, step)
    rules = _rules(conditions or [], clocks, curve_share)
    table = clocks.table
    n, arms = faults.runs, len(scenario.robots)
    horizon = motion.duration / faults.share.min() + 2.0 * faults.lost_time().max() + 2.0 * motion.duration + 1.0
    # The plan starts at rest, where the clock's rate moves no joint: it starts at the fault's rate.
    theta, c = np.zeros((n, arms)), faults.rate(0.0)
    states = [_positions(table, theta)]
    clock_states = [(theta, c)]
    waits, stops = np.zeros((n, arms)), np.zeros((n, arms), dtype=int)
    for k in range(1, int(np.ceil(horizon / step)) + 1):
        rate = faults.rate((k - 1) * step)
        s = states[-1]
        stop, ceiling = _guard(rules, s)
        theta, c_new = _advance(clocks, theta, c, rate, stop, ceiling, step, clock_share)
        if conditions is not None:
            theta = _skip_rest(clocks, theta, np.minimum(k * step, stop))
        # At rest with a wait point ahead and no fault holding it: waiting for a handshake.
        held = (c_new <= RESTING) & np.isfinite(stop) & (rate > 0.0)
        stops += held & (c > RESTING)
        waits += step * (held & (c <= RESTING))
        c = c_new
        states.append(_positions(table, theta))
        clock_states.append((theta, c))
        if np.all(states[-1] >= 1.0 - DONE):
            break
    theta_all, rate_all = (np.array(column) for column in zip(*clock_states, strict=True))
    # Arrived where the runs' own steering says so, so that the cycle ends on the step the loop did.
    steered = np.array(states)
    recorded = np.where(steered >= 1.0 - DONE, 1.0, _planned_positions(motion, theta_all))
    chosen = list(itertools.combinations(range(arms), 2)) if pairs is None else list(pairs)
    return _finish(scenario, chosen, clocks, step, recorded, (theta_all, rate_all), waits, stops)


#: An arm within this of s = 1 has arrived (the plan tables end there to rounding).
DONE = 1e-9


@dataclass(frozen=True)
class _Rule:
    """One arm's handshakes: wait points (h,), the arms waited for (h,, indices from 0) and their positions to
    reach (h,), the plan time it must not pass at each (h,), s, its stopping curves (h, K) and the table's time
    step, s."""

    wait: FloatArray
    until: NDArray[np.int_]
    passed: FloatArray
    stop: FloatArray
    curves: FloatArray
    spacing: float


def _rules(conditions: list[Handshake], clocks: Clocks, share: float) -> list[_Rule]:
    """Per arm (from 0), its handshakes with the stopping curves of their wait points."""
    rules = []
    for arm in range(1, clocks.limit.shape[0] + 1):
        mine = [c for c in conditions if c.waiting == arm]
        # The last plan time at the wait point: the clock may run through a planned rest there.
        wait = np.array([c.wait_s for c in mine])
        stop = np.minimum(clocks.table.last(arm - 1, wait), clocks.table.t[-1])
        spacing = float(clocks.table.t[1] - clocks.table.t[0])
        index = np.floor(stop / spacing + 1e-9).astype(int)
        curves = clocks.stopping_curves(arm - 1, index, share)
        until = np.array([c.until - 1 for c in mine], dtype=int)
        rules.append(_Rule(wait, until, np.array([c.passed_s for c in mine]), index * spacing, curves, spacing))
    return rules


def _guard(rules: list[_Rule], s: FloatArray) -> tuple[FloatArray, Callable[[FloatArray], FloatArray]]:
    """The plan time each arm must not pass for the nearest unmet wait point ahead (``inf``: none), (n, N),
    and the clock-rate ceiling that sets at any plan times (n, N)."""
    stop = np.full(s.shape, np.inf)
    chosen = np.full(s.shape, -1)
    for arm, rule in enumerate(rules):
        if not len(rule.wait):
            continue
        unmet = s[:, rule.until] < rule.passed[None, :]
        ahead = rule.wait[None, :] >= s[:, arm, None] - DONE
        candidates = np.where(unmet & ahead, rule.wait[None, :], np.inf)
        chosen[:, arm] = np.where(np.isfinite(candidates.min(axis=1)), candidates.argmin(axis=1), -1)
        stop[:, arm] = np.where(chosen[:, arm] >= 0, rule.stop[np.maximum(chosen[:, arm], 0)], np.inf)

    def ceiling(theta: FloatArray) -> FloatArray:
        top = np.full(theta.shape, np.inf)
        for arm, rule in enumerate(rules):
            active = chosen[:, arm] >= 0
            if not active.any():
                continue
            # The curve falls with theta: its value at the cell's far end is a safe ceiling inside the cell.
            g = np.minimum(np.ceil(theta[active, arm] / rule.spacing - 1e-9).astype(int), rule.curves.shape[1] - 1)
            top[active, arm] = rule.curves[chosen[active, arm], g]
        return top

    return stop, ceiling


def _advance(
    clocks: Clocks,
    theta: FloatArray,
    c: FloatArray,
    rate: FloatArray,
    stop: FloatArray,
    ceiling: Callable[[FloatArray], FloatArray],
    step: float,
    share: float,
) -> tuple[FloatArray, FloatArray]:
    """One step of every arm's clock: toward the fault's rate, braking where a wait point needs it.

    The clock rate changes at a constant ``dc/dt`` over the step within
    :meth:`ClockWindow.rate_change`; where the step would leave the rate above the
    stopping curve one more step on (or pass the wait point), the arm brakes
    as hard as the limits allow instead. Returns the new clock and its rate.
    """
    spacing = clocks.table.t[1] - clocks.table.t[0]
    k = np.clip((theta / spacing).astype(int), 0, len(clocks.table.t) - 1)
    change, low = _rate_changes(clocks, k, c, (rate, np.zeros_like(c)), step, share)
    c_next = np.maximum(c + change * step, 0.0)
    theta_next = theta + 0.5 * (c + c_next) * step
    # The ceiling is read a step further on: the next check comes only after the next step, by which time a
    # steep curve has fallen further than the clock can brake in it, and the clamp at the wait point would
    # stop the arm beyond its acceleration limit.
    braking = (c_next > ceiling(theta_next + c_next * step)) | (theta_next > stop)
    c_next = np.where(braking, np.maximum(c + low * step, 0.0), c_next)
    # The clamp is the guarantee (an arm never passes its wait point); the curves keep it from binding.
    theta_next = np.minimum(theta + 0.5 * (c + c_next) * step, np.minimum(stop, clocks.table.t[-1]))
    return theta_next, c_next


def _rate_changes(
    clocks: Clocks,
    k: NDArray[np.int_],
    c: FloatArray,
    targets: tuple[FloatArray, ...],
    step: float,
    share: float,
) -> list[FloatArray]:
    """The ``dc/dt`` (n, N) of one step from rate ``c`` toward each of ``targets`` within the limits at both ends
    of the step.

    The bounds of :meth:`ClockWindow.rate_change` move with ``c^2``; they are read
    at the rate now (once, for every target) and at the rate the first reading
    reaches, and the tighter is kept: over a step between the two the limits
    then hold. Where the second reading allows no rise at all (an arm
    restarting, at rest, where its plan sets off at the full limit: any full
    step up would exceed it), the rise goes to the rate at which the bound
    still allows it (:meth:`ClockWindow.fastest_next_rate`), or the arm would never restart.
    """
    window = clocks.window(k)
    low, high = window.rate_change(c, share)
    rise = np.maximum((window.fastest_next_rate(c, step, share) - c) / step, 0.0)
    changes = []
    for target in targets:
        first = np.clip((target - c) / step, low, high)
        low2, high2 = window.rate_change(np.maximum(c + first * step, 0.0), share)
        read = np.minimum(high, high2)
        changes.append(
            np.clip((target - c) / step, np.maximum(low, low2), np.where(read > 0.0, read, np.minimum(high, rise)))
        )
    return changes


def _skip_rest(clocks: Clocks, theta: FloatArray, now: FloatArray) -> FloatArray:
    """Each arm in a planned rest skips it up to plan time ``now`` ((n, N), s): its position does not change,
    and the plan is at rest at both ends, so its joints stay within their limits."""
    spacing = clocks.table.t[1] - clocks.table.t[0]
    k = np.clip((theta / spacing).astype(int), 0, len(clocks.table.t) - 1)
    end = clocks.table.t[np.take_along_axis(clocks.rest_end, k, axis=0)]
    return np.maximum(theta, np.minimum(end, now))


def _planned_positions(motion: Motion, theta: FloatArray) -> FloatArray:
    """``s`` (m, n, N) of each arm where the plan itself has it at its clock ``theta`` (m, n, N), s.

    The runs steer by the plan's table (:func:`_positions`), whose linear
    reading is off by up to ~1e-8 of ``s`` where the path acceleration is
    large; the recorded runs read the plan exactly, or second differences of
    the exported positions would show that as acceleration.
    """
    s = np.empty_like(theta)
    # A motion of one law per arm reads each arm alone; any other reads every arm at each arm's clock.
    laws = getattr(motion, "laws", None)
    for arm in range(theta.shape[-1]):
        times = theta[..., arm].ravel()
        read = laws[arm].evaluate(times)[0] if laws is not None else motion.progress(times)[0][:, arm]
        s[..., arm] = read.reshape(theta.shape[:-1])
    return s


def _positions(table: PlanTable, theta: FloatArray) -> FloatArray:
    """``s`` (n, N) of arms at plan times ``theta``."""
    return np.column_stack([np.interp(theta[:, i], table.t, table.s[:, i]) for i in range(theta.shape[1])])


def _finish(
    scenario: Scenario | Cell,
    pairs: list[tuple[int, int]],
    plan: Clocks,
    step: float,
    s: FloatArray,
    clocks: tuple[FloatArray, FloatArray],
    waits: FloatArray,
    stops: NDArray[np.int_],
) -> Replay:
    t: FloatArray = step * np.arange(len(s), dtype=float)
    at_goal = np.all(s >= 1.0 - DONE, axis=2)
    done = np.where(at_goal.any(axis=0), t[np.argmax(at_goal, axis=0)], np.inf)
    # Clearance on the exact geometry every other step (2 ms at the default step): the arms move little between.
    sampled = s[::2]
    slack = np.full(s.shape[1], np.inf)
    for i, j in pairs:
        pair = scenario.pair(i, j) if isinstance(scenario, Cell) else scenario
        slack = np.minimum(slack, pair.slack(sampled[..., i], sampled[..., j]).min(axis=0))
    return Replay(t, s, *clocks, plan, slack + scenario.clearance, done, waits, stops)


#: One parsed command-line fault: the arm (from 0) and its numbers (``schedule.cli.parse_fault``).
Fault = tuple[int, tuple[float, ...]]
