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
(:class:`~coordchart.schedule.execution.clocks.Clocks`).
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
from ..model.motion import Motion
from ..model.trajectory import Trajectory
from .clocks import CLOCK_SHARE, CURVE_SHARE, REPLAY_STEP, RESTING, Clocks
from .handshakes import Handshake
from .margin import PlanTable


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
        rate changes linearly (:class:`~coordchart.schedule.execution.clocks.Clocks`).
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
        ``qdd = c^2 a(theta) + v(theta) dc/dt`` (:class:`~coordchart.schedule.execution.clocks.Clocks`), with ``v`` and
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

    Each arm runs its planned law on its own clock (:class:`~coordchart.schedule.execution.clocks.Clocks`), whose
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
    :meth:`~coordchart.schedule.execution.clocks.ClockWindow.rate_change`; where the step would leave the rate above the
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

    The bounds of :meth:`~coordchart.schedule.execution.clocks.ClockWindow.rate_change` move with ``c^2``; they are read
    at the rate now (once, for every target) and at the rate the first reading
    reaches, and the tighter is kept: over a step between the two the limits
    then hold. Where the second reading allows no rise at all (an arm
    restarting, at rest, where its plan sets off at the full limit: any full
    step up would exceed it), the rise goes to the rate at which the bound
    still allows it
    (:meth:`~coordchart.schedule.execution.clocks.ClockWindow.fastest_next_rate`),
    or the arm would never restart.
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
    # A motion that reads as one law per arm (each arm on its own, or along a curve) is read arm by arm.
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
        # Runs rest before they start, in pauses and at the goal: each distinct configuration is measured once (the
        # two positions read as one complex number, which np.unique sorts far faster than rows).
        configurations = np.stack([sampled[..., i], sampled[..., j]], axis=-1).reshape(-1, 2)
        unique, inverse = np.unique(configurations.view(np.complex128).ravel(), return_inverse=True)
        points = unique.view(np.float64).reshape(-1, 2)
        measured = pair.slack(points[:, 0], points[:, 1])[inverse.ravel()].reshape(sampled.shape[:2])
        slack = np.minimum(slack, measured.min(axis=0))
    return Replay(t, s, *clocks, plan, slack + scenario.clearance, done, waits, stops)


#: One parsed command-line fault: the arm (from 0) and its numbers (``schedule.cli.parse_fault``).
Fault = tuple[int, tuple[float, ...]]
