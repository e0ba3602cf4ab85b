"""Schedules that survive a real cell: timing margin, position-based handshakes, replay under timing faults.

A timed schedule is safe only while both arms run on time. Three tools:

- :func:`timing_margin`: how late or early each arm may run, independently,
  before the cell loses its clearance;
- :func:`handshakes`: wait conditions on positions ("robot 2 does not pass
  ``s2 = b`` until robot 1 has reached ``s1 >= a``") that make *every*
  monotone execution respecting them collision-free, whatever the timing;
- :func:`replay`: a simulator of both arms under injected faults (late start,
  pauses, an arm slowed to a share of its speed), timed or with handshakes.

A handshake is free on time only where the plan lets the other arm pass
sooner than the waiting arm needs to stop: the waiting arm must start braking
before the condition can hold. A minimum-time plan passes every chart
obstacle as closely as its planning margin allows (its timing margin is a
few microseconds), so on time its handshakes cost the braking at each
critical passage; :func:`replay` measures it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from chart.coordination import CoordinationChart
from chart.scenario import Scenario, load_scenario
from chart.types import FloatArray
from schedule.baselines import arm_profiles, shared_zones
from schedule.motion import IndependentMotion, Motion, Trajectory, joint_motion

if TYPE_CHECKING:
    from schedule.result import Result


#: Plan time step of the tables of ``s_i(t)`` from which arrival times are read, s.
TABLE_STEP = 1e-4
#: Time step of the exact lag scan and of the dense check of a bracketed lag, s.
LAG_CHECK_STEP = 2e-4
#: Lags tried per side before bisection (a colliding lag interval narrower than span / LAG_SAMPLES could be missed;
#: the chart estimate bounds the search, and the tests cross-check both).
LAG_SAMPLES = 40
#: A lag is bisected to this width, s.
LAG_TOLERANCE = 1e-7
#: Raster cells per axis of the chart obstacles the handshake staircases enclose.
HANDSHAKE_CELLS = 400
#: Extra cells between a staircase corner and the obstacle it encloses (the raster reads the chart between columns).
HANDSHAKE_PAD = 1
#: Handshake pairs per chart obstacle written by the command line.
PAIRS = 8
#: Simulation step of :func:`replay`, s.
REPLAY_STEP = 1e-3


@dataclass(frozen=True)
class PlanTable:
    """A plan's ``s_i(t)`` on a fine time grid, and the arrival times it implies.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Plan times from 0 to the duration, step about :data:`TABLE_STEP`, s.
    s : ndarray, shape (n, 2)
        Each arm's progress, non-decreasing.
    sd : ndarray, shape (n, 2)
        ``ds/dt``, 1/s.
    """

    t: FloatArray
    s: FloatArray
    sd: FloatArray

    @classmethod
    def of(cls, motion: Motion, step: float = TABLE_STEP) -> PlanTable:
        """Tabulate ``motion.progress`` (works for independent laws and for curves alike)."""
        t = np.linspace(0.0, motion.duration, max(int(np.ceil(motion.duration / step)), 2) + 1)
        s, sd, _ = motion.progress(t)
        return cls(t, np.maximum.accumulate(s, axis=0), sd)

    def first(self, arm: int, s: FloatArray) -> FloatArray:
        """First plan time arm ``arm`` (0 or 1) is at ``s`` (shape (m,)); ``-inf`` at 0 (it rests there before), s."""
        s = np.asarray(s, dtype=float)
        k = np.clip(np.searchsorted(self.s[:, arm], s, side="left"), 0, len(self.t) - 1)
        return np.where(s <= self.s[0, arm], -np.inf, self.t[k])

    def last(self, arm: int, s: FloatArray) -> FloatArray:
        """Last plan time arm ``arm`` is at ``s``; ``+inf`` at its end value (it rests there after), s."""
        s = np.asarray(s, dtype=float)
        k = np.clip(np.searchsorted(self.s[:, arm], s, side="right") - 1, 0, len(self.t) - 1)
        return np.where(s >= self.s[-1, arm], np.inf, self.t[k])


def chart_timing_margin(chart: CoordinationChart, table: PlanTable) -> float:
    """The timing margin read from the chart's columns (see :func:`timing_margin`), s.

    For column ``a = s1_k`` and collision interval ``[lo, hi]`` the plan passes
    either below (robot 1 first: robot 2 reaches ``lo`` after robot 1 has left
    ``a``) or above; since arrival times grow with ``s``, the least time gap
    over the interval is at the end the plan passes, so only interval ends are
    read. ``inf`` on a free chart.
    """
    gaps = [np.inf]
    for a, column in zip(chart.s1, chart.intervals, strict=True):
        if not len(column):
            continue
        first1, last1 = table.first(0, np.array([a]))[0], table.last(0, np.array([a]))[0]
        lo, hi = column[:, 0], column[:, 1]
        below = table.first(1, lo) - last1  # robot 2 reaches the obstacle after robot 1 has left a
        above = first1 - table.last(1, hi)  # robot 2 has left the obstacle before robot 1 reaches a
        gaps.append(float(np.max(np.stack([below, above]), axis=0).min()))
    return 0.5 * min(gaps)


def lag_margin(
    scenario: Scenario,
    motion: Motion,
    lag: float,
    step: float = LAG_CHECK_STEP,
    window: tuple[float, float] | None = None,
) -> float:
    """Least chart margin (link gap minus clearance) when robot 2 runs ``lag`` seconds behind its plan.

    Robot 1 follows ``s1(t)``, robot 2 ``s2(t - lag)``; both rest at their ends
    outside the plan's time range. Exact geometry (:meth:`Scenario.margin`),
    sampled every ``step`` seconds over ``window`` (default: the whole motion).
    """
    start, end = window if window is not None else (min(0.0, lag), motion.duration + max(0.0, lag))
    if end < start:
        return np.inf
    t = np.linspace(start, end, max(int(np.ceil((end - start) / step)), 1) + 1)
    s1 = motion.progress(t)[0][:, 0]
    s2 = motion.progress(t - lag)[0][:, 1]
    return float(scenario.margin(s1, s2).min())


@dataclass(frozen=True)
class _LagCheck:
    """Exact lag checks restricted to the times both arms are inside their shared zones (only there can they meet)."""

    scenario: Scenario
    motion: Motion
    window1: tuple[float, float]
    window2: tuple[float, float]

    @classmethod
    def of(cls, scenario: Scenario, chart: CoordinationChart, motion: Motion, table: PlanTable) -> _LagCheck:
        zones = shared_zones(chart)
        if zones is None:
            raise ValueError("a free chart has no shared zones to check")
        zone1, zone2 = zones
        windows = [
            (float(table.first(i, np.array([lo]))[0]), float(table.last(i, np.array([hi]))[0]))
            for i, (lo, hi) in enumerate((zone1, zone2))
        ]
        return cls(scenario, motion, windows[0], windows[1])

    def margin(self, lag: float, step: float = LAG_CHECK_STEP) -> float:
        """:func:`lag_margin` at ``lag`` over the window where both arms are in their zones."""
        start = max(self.window1[0], self.window2[0] + lag, min(0.0, lag) - step)
        end = min(self.window1[1], self.window2[1] + lag, self.motion.duration + max(0.0, lag) + step)
        return lag_margin(self.scenario, self.motion, lag, step, (start - step, end + step))

    def first_colliding(self, sign: float, span: float) -> float:
        """The least ``|lag|`` of the given sign within ``span`` at which the lagged plan collides, from below.

        Returns the largest lag checked clear under it (``inf``: no collision within ``span``).
        """
        clear = 0.0
        for size in np.linspace(0.0, span, LAG_SAMPLES + 1)[1:]:
            if self.margin(sign * size) < 0.0:
                lo, hi = clear, float(size)
                # Relative as well as absolute: a plan that touches its clearance has a margin far below 1e-7 s.
                while hi - lo > min(LAG_TOLERANCE, 0.01 * hi):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if self.margin(sign * mid, LAG_CHECK_STEP / 4) >= 0.0 else (lo, mid)
                # The largest lag proven clear, so the margin is never overstated.
                return lo
            clear = float(size)
        return np.inf


def timing_margin(scenario: Scenario, chart: CoordinationChart, motion: Motion) -> float:
    """Largest ``tau`` (s) such that each arm may run up to ``tau`` late or early, independently, at every moment.

    Derivation. Let ``T_i(x)`` be the set of plan times at which arm ``i`` is
    at ``s_i = x`` (an interval: a point while it moves, the whole rest when it
    rests; unbounded at ``s = 0`` before its start and at ``s = 1`` after its
    end). An execution runs arm ``i`` at ``s_i(t + d_i(t))`` with
    ``|d_i(t)| <= tau``. The arms are at a blocked chart point ``(a, b)`` at
    some time ``t`` exactly when there are ``t1 in T_1(a)`` and
    ``t2 in T_2(b)`` with ``|t1 - t| <= tau`` and ``|t2 - t| <= tau``, which is
    possible (take ``t`` midway) iff ``dist(T_1(a), T_2(b)) <= 2 tau``. So

        tau = 1/2 * min over blocked (a, b) of dist(T_1(a), T_2(b)).

    Equivalently, the pairs ``(t1, t2)`` with ``|t1 - t2| <= 2 tau`` are exactly
    the plan with robot 2 shifted by one constant lag ``|lag| <= 2 tau``; so
    ``2 tau`` is the least ``|lag|`` of a constant relative shift that collides
    (one arm alone may thus be shifted by up to ``2 tau``). Per chart column
    the least gap is at the interval end the plan passes (arrival times grow
    with ``s``), so only the obstacle boundary matters.

    Computed twice: from the chart's interval ends (:func:`chart_timing_margin`,
    exact at the columns, to :data:`TABLE_STEP`) and on the exact geometry,
    scanning constant lags up to a few times the chart's value and bisecting
    the first colliding lag on each side to :data:`LAG_TOLERANCE`. The exact
    value is returned (``inf`` on a free chart).
    """
    table = PlanTable.of(motion)
    estimate = chart_timing_margin(chart, table)
    if not np.isfinite(estimate):
        return np.inf
    check = _LagCheck.of(scenario, chart, motion, table)
    span = 4.0 * estimate + 4.0 * TABLE_STEP
    exact = 0.5 * min(check.first_colliding(sign, span) for sign in (1.0, -1.0))
    return exact if np.isfinite(exact) else estimate


@dataclass(frozen=True)
class Handshake:
    """Robot ``waiting`` does not move past ``s = wait_s`` until robot ``until`` has reached ``s >= passed_s``.

    Parameters
    ----------
    waiting, until : int
        Robot numbers, 1 or 2 (as in the files).
    wait_s, passed_s : float
        Path positions, normalized arc length.
    wait_t, passed_t : float
        Planned times at which the arms reach those positions, s.
    slack : float
        Planned time between the ``until`` arm passing and the ``waiting`` arm
        leaving ``wait_s``, s. Negative: the plan itself enters the forbidden
        quadrant, so on time the waiting arm stops here; below the arm's
        stopping time it still slows here.
    """

    waiting: int
    until: int
    wait_s: float
    passed_s: float
    wait_t: float
    passed_t: float
    slack: float

    def as_dict(self, scenario: Scenario) -> dict:
        """The ``handshakes.json`` entry: ``s``, joint angles ``q`` (rad) and planned time ``t`` (s) of both."""

        def point(robot: int, s: float, t: float) -> dict:
            q = scenario.robots[robot - 1].positions(np.array([s]))[0]
            return {"s": s, "q": [float(v) for v in q], "t": t}

        return {
            "waiting": self.waiting,
            "wait_at": point(self.waiting, self.wait_s, self.wait_t),
            "until": self.until,
            "passed": point(self.until, self.passed_s, self.passed_t),
        }


def handshakes(
    chart: CoordinationChart, motion: Motion, pairs: int = PAIRS, cells: int = HANDSHAKE_CELLS
) -> list[Handshake]:
    """Wait conditions, ``pairs`` per chart obstacle, that keep any monotone execution off every obstacle.

    Each obstacle is passed by the plan on one side (its route). If robot 1
    passes it first (the plan runs below-right), the obstacle's extent in
    ``s1`` is cut into ``pairs`` pieces; piece ``k`` gives the condition
    "robot 2 waits at ``b_k`` until ``s1 >= a_k``", with ``a_k`` just beyond
    the piece's right end and ``b_k`` just below the piece's lowest blocked
    point. Robot 2 first is the same with the axes exchanged. Each
    :attr:`Handshake.slack` says how long before the waiting arm leaves its
    wait point the plan meets the condition: a plan that passes an obstacle
    closer than the raster's cells (a minimum-time plan does, by design)
    has a negative slack there and, on time, slows at that handshake
    (:func:`replay` measures by how much).

    Proof of safety. The condition forbids the open quadrant
    ``Q_k = {s1 < a_k, s2 > b_k}``: robot 2 is never beyond ``b_k`` while robot
    1 is short of ``a_k`` (and once ``s1 >= a_k`` it stays so, the arms moving
    monotonically). Every obstacle point ``(x, y)`` lies in some piece ``k``:
    ``x < a_k`` and ``y > b_k``, so it lies in ``Q_k``. The union of the
    quadrants is a staircase enclosing the obstacle, and an execution that
    respects every condition never enters it, whatever its timing.
    No deadlock: an execution stuck with robot 2 held by ``Q = {s1 < a,
    s2 > b}`` and robot 1 held by ``R = {s2 < a', s1 > b'}`` sits at
    ``(b', b)`` with ``b' < a`` and ``b < a'``, so ``Q`` and ``R`` overlap; a
    monotone curve from (0, 0) to (1, 1) crossing ``s1 = b' + 0`` must then
    enter one of them, and the plan enters none when every slack is >= 0.

    The obstacles are the connected blocked regions of the chart's
    conservative raster (``cells`` per axis), padded by :data:`HANDSHAKE_PAD`
    cells. More pairs give a tighter staircase: fewer and shorter waits.

    Returns
    -------
    list of Handshake
        Empty on a free chart.
    """
    # scipy.ndimage costs about 0.3 s to import; only handshakes need it, not every solve's timing margin.
    from scipy import ndimage

    table = PlanTable.of(motion)
    blocked = chart.occupancy(cells2=cells, conservative=True, cells1=cells)
    blocked = ndimage.binary_dilation(blocked, iterations=HANDSHAKE_PAD)
    labels, count = ndimage.label(blocked)
    found: list[Handshake] = []
    for component in range(1, count + 1):
        mine = labels == component
        first = _passes_first(mine, table)
        # Robot 2 first is robot 1 first on the transposed raster with the arms exchanged.
        raster, waiting = (mine, 1) if first == 0 else (mine.T, 0)
        found.extend(_handshake(table, waiting, *corner) for corner in _staircase(raster, pairs))
    return found


def _passes_first(mine: NDArray[np.bool_], table: PlanTable) -> int:
    """Which arm (0 or 1) the plan lets pass this raster obstacle first."""
    n1, n2 = mine.shape
    columns = np.flatnonzero(mine.any(axis=1))
    i = int(columns[len(columns) // 2])
    lowest = int(np.argmax(mine[i]))
    a = (i + 0.5) / n1
    s2_then = np.interp(a, table.s[:, 0], table.s[:, 1])  # robot 2's position when robot 1 is at a
    return 0 if s2_then < lowest / n2 else 1


def _staircase(raster: NDArray[np.bool_], pairs: int) -> list[tuple[float, float]]:
    """Corners ``(b, a)`` of ``pairs`` quadrants ``{x < a, y > b}`` covering the raster's blocked cells.

    A quadrant covers one run of columns: ``a`` at the run's right edge and
    ``b`` at the lower edge of its lowest blocked cell. Starting from one run,
    the run and column whose split shrinks the union of the quadrants most is
    split, until there are ``pairs`` runs; a split only shrinks a quadrant
    (``a`` no larger, ``b`` no lower), so more pairs never forbid more.
    """
    n1, n2 = raster.shape
    present = raster.any(axis=1)
    columns = np.flatnonzero(present)
    low = np.where(present, np.argmax(raster, axis=1), n2)
    runs = [(int(columns[0]), int(columns[-1]))]
    while len(runs) < pairs:
        best = (
            min(
                (_forbidden_area(low, [*runs[:k], (i0, m - 1), (m, i1), *runs[k + 1 :]]), k, m)
                for k, (i0, i1) in enumerate(runs)
                for m in range(i0 + 1, i1 + 1)
                if low[i0:m].min() < n2 and low[m : i1 + 1].min() < n2
            )
            if any(i1 > i0 for i0, i1 in runs)
            else None
        )
        if best is None:
            break
        _, k, m = best
        i0, i1 = runs[k]
        runs[k : k + 1] = [(i0, m - 1), (m, i1)]
    return [(float(low[i0 : i1 + 1].min() / n2), float(min((i1 + 1) / n1, 1.0))) for i0, i1 in runs]


def _forbidden_area(low: NDArray[np.int_], runs: list[tuple[int, int]]) -> int:
    """Raster cells the quadrants of consecutive column runs forbid (a column is forbidden above the
    lowest ``b`` of the runs ending at or right of it)."""
    floors = np.minimum.accumulate(np.array([low[i0 : i1 + 1].min() for i0, i1 in runs])[::-1])[::-1]
    widths = np.array([i1 + 1 for _, i1 in runs]) - np.array([0] + [i1 + 1 for _, i1 in runs[:-1]])
    return int((widths * (len(low) - floors)).sum())


def _handshake(table: PlanTable, waiting: int, wait_s: float, passed_s: float) -> Handshake:
    until = 1 - waiting
    passed_t = float(max(table.first(until, np.array([passed_s]))[0], 0.0))
    wait_t = float(max(table.first(waiting, np.array([wait_s]))[0], 0.0))
    leaves = float(table.last(waiting, np.array([wait_s]))[0])
    return Handshake(waiting + 1, until + 1, wait_s, passed_s, wait_t, passed_t, leaves - passed_t)


def write_handshakes(scenario: Scenario, margin: float, found: list[Handshake]) -> dict:
    """The ``handshakes.json`` document (SCENARIO.md): the timing margin, s, and every condition."""
    return {"timing_margin": margin, "handshakes": [h.as_dict(scenario) for h in found]}


def handshakes_document(result: Result, pairs: int = PAIRS) -> dict:
    """``handshakes.json`` of a solve result's chosen schedule."""
    found = handshakes(result.chart, result.best.motion, pairs)
    return write_handshakes(result.scenario, result.timing_margin, found)


@dataclass(frozen=True)
class Faults:
    """Timing faults of ``n`` runs, each arm independently.

    Parameters
    ----------
    delay : ndarray, shape (n, 2)
        Late start of each arm, s (>= 0).
    share : ndarray, shape (n, 2)
        Share of its planned speed each arm runs at, in (0, 1].
    pauses : ndarray, shape (n, 2, m, 2)
        Start (time since the cycle began) and length of up to ``m`` pauses per arm, s;
        an arm in a pause stands still (its plan clock stops).
    """

    delay: FloatArray
    share: FloatArray
    pauses: FloatArray

    @classmethod
    def none(cls, n: int = 1) -> Faults:
        """``n`` runs exactly on time."""
        return cls(np.zeros((n, 2)), np.ones((n, 2)), np.zeros((n, 2, 0, 2)))

    @classmethod
    def late(cls, arm: int, delays: FloatArray) -> Faults:
        """One run per delay in ``delays`` (shape (n,), s), arm ``arm`` (0 or 1) starting that late."""
        delays = np.atleast_1d(np.asarray(delays, dtype=float))
        faults = cls.none(len(delays))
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
    ) -> Faults:
        """``n`` random draws, each fault present with probability 1/2 per arm.

        Faults: late by up to ``delay`` s; two pauses of up to ``pause`` s each
        at random times within ``horizon`` s; a share of speed down to ``slowest``.
        """
        present = rng.random((n, 2, 3)) < 0.5
        delays = np.where(present[..., 0], rng.uniform(0.0, delay, (n, 2)), 0.0)
        shares = np.where(present[..., 1], rng.uniform(slowest, 1.0, (n, 2)), 1.0)
        starts = rng.uniform(0.0, horizon, (n, 2, 2))
        lengths = np.where(present[..., 2:3], rng.uniform(0.0, pause, (n, 2, 2)), 0.0)
        return cls(delays, shares, np.stack([starts, lengths], axis=-1))

    @property
    def runs(self) -> int:
        """Number of runs ``n``."""
        return len(self.delay)

    def rate(self, t: float) -> FloatArray:
        """Plan-clock rate of each arm at time ``t``: 0 before its start and in a pause, else its share, (n, 2)."""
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
    s, sd : ndarray, shape (m, n, 2)
        Each arm's progress and its rate (1/s) in each run.
    min_clearance : ndarray, shape (n,)
        Least distance between link surfaces in each run, length unit (exact geometry at every other step).
    cycle_time : ndarray, shape (n,)
        Time until both arms are at rest at s = 1, s (``inf``: not within the horizon).
    waits : ndarray, shape (n, 2)
        Time each arm stood still at a handshake, s.
    stops : ndarray of int, shape (n, 2)
        How often each arm braked for a handshake.
    """

    t: FloatArray
    s: FloatArray
    sd: FloatArray
    min_clearance: FloatArray
    cycle_time: FloatArray
    waits: FloatArray
    stops: NDArray[np.int_]

    def trajectory(self, scenario: Scenario, run: int = 0) -> Trajectory:
        """Run ``run`` as a joint trajectory (the ``trajectory.csv`` columns), up to its cycle time."""
        end = (
            int(np.searchsorted(self.t, self.cycle_time[run] - 1e-12)) + 1
            if np.isfinite(self.cycle_time[run])
            else len(self.t)
        )
        t, s, sd = self.t[:end], self.s[:end, run], self.sd[:end, run]
        s = np.where(s >= 1.0 - DONE, 1.0, s)  # arrived: exactly at the goal, as trajectory.csv promises
        sdd = np.gradient(sd, t, axis=0) if len(t) > 1 else np.zeros_like(sd)
        return Trajectory(t, s, *joint_motion(scenario, s, sd, sdd))


#: Path samples of the braking tables.
BRAKE_GRID = 2001
#: Least braking deceleration, as a share of ``min A / |q'|`` at the same ``s``, where the bound leaves no room.
BRAKE_FLOOR = 0.1


@dataclass(frozen=True)
class Brakes:
    """Each arm's path deceleration within its joint limits, and the fastest rates it can still stop from.

    Along the path ``qdd = q''(s) sd^2 + q'(s) sdd``, so ``|qdd| <= |q''| sd^2 + |q'| |sdd|``:
    a path deceleration (or acceleration) of ``D(s, sd) = min_j (A_j - |q''_j| sd^2) / |q'_j|``
    keeps every joint within its limit ``A_j``. Where the path's curvature
    leaves no room at that rate (the bound is not positive), :data:`BRAKE_FLOOR`
    of ``min_j A_j / |q'_j|`` is used instead, and the replayed joint
    accelerations show it.

    Parameters
    ----------
    grid : ndarray, shape (G,)
        Path positions, uniform on [0, 1].
    steep, bend : ndarray, shape (2, G, 2)
        ``|q'|`` and ``|q''|`` of arm, position, joint.
    limit : ndarray, shape (2, 2)
        Acceleration limit of arm, joint, rad/s^2.
    """

    grid: FloatArray
    steep: FloatArray
    bend: FloatArray
    limit: FloatArray

    @classmethod
    def of(cls, scenario: Scenario) -> Brakes:
        grid = np.linspace(0.0, 1.0, BRAKE_GRID)
        parts = [robot.evaluate(grid) for robot in scenario.robots]
        steep = np.maximum(np.abs(np.stack([p[1] for p in parts])), 1e-12)
        bend = np.abs(np.stack([p[2] for p in parts]))
        limit = np.array([np.asarray(arm.acceleration_limit, dtype=float) for arm in scenario.arms])
        return cls(grid, steep, bend, limit)

    def deceleration(self, arm: int, s: FloatArray, sd: FloatArray) -> FloatArray:
        """``D(s, sd)`` of arm ``arm`` at positions ``s`` and rates ``sd`` (same shape), 1/s^2."""
        g = np.clip(np.rint(s * (len(self.grid) - 1)).astype(int), 0, len(self.grid) - 1)
        limit = self.limit[arm]
        room = ((limit - self.bend[arm, g] * np.asarray(sd)[..., None] ** 2) / self.steep[arm, g]).min(axis=-1)
        floor = BRAKE_FLOOR * (limit / self.steep[arm, g]).min(axis=-1)
        return np.maximum(room, floor)

    def stopping_curve(self, arm: int, stop: float) -> FloatArray:
        """Fastest rate at each grid position from which arm ``arm`` brakes to rest by ``stop``, shape (G,), 1/s.

        Integrated backward from rest at ``stop``: ``d(sd^2)/ds = -2 D``, with ``D``
        taken at the larger rate of each step (it falls as the rate grows),
        so the curve errs on the slow side. Zero at and beyond ``stop``.
        """
        # A plain loop over Python floats: the integration is sequential, and numpy per step would dominate.
        steep, bend = self.steep[arm].tolist(), self.bend[arm].tolist()
        limit = self.limit[arm].tolist()

        def decel(g: int, rate: float) -> float:
            room = min((limit[j] - bend[g][j] * rate * rate) / steep[g][j] for j in (0, 1))
            return max(room, BRAKE_FLOOR * min(limit[j] / steep[g][j] for j in (0, 1)))

        curve = np.zeros(len(self.grid))
        last = int(np.floor(stop * (len(self.grid) - 1) + 1e-9))
        ds = float(self.grid[1] - self.grid[0])
        rate = float(np.sqrt(2.0 * decel(last, 0.0) * max(stop - float(self.grid[last]), 0.0)))
        curve[last] = rate
        for g in range(last - 1, -1, -1):
            guess = (rate * rate + 2.0 * decel(g, rate) * ds) ** 0.5
            rate = (rate * rate + 2.0 * decel(g, guess) * ds) ** 0.5
            curve[g] = rate
        return curve


def replay(
    scenario: Scenario,
    motion: Motion,
    faults: Faults,
    conditions: list[Handshake] | None = None,
    step: float = REPLAY_STEP,
) -> Replay:
    """Run both arms under timing faults, timed (``conditions=None``) or with handshakes, all runs at once.

    Timed, each arm follows its planned law ``s_i(theta)`` on its own clock
    ``theta``, which runs at the fault's rate (0 before a late start and in a
    pause, the share when slowed). With handshakes an arm also keeps its rate
    below the :meth:`Brakes.stopping_curve` of the nearest wait point ahead
    whose condition is unmet: when its next step would break that, it brakes
    at ``D(s, sd)`` instead (within its joint limits) and stops at or before
    the wait point (clamped there against rounding). Once the condition holds
    it accelerates at ``D`` back up to its planned rate at that ``s`` and
    rejoins its clock there. Braking and catching up keep the joints within
    their acceleration limits, but the path acceleration jumps where an arm
    rejoins its clock: the replayed accelerations (finite differences of the
    rates) exceed the limits there by up to about 45 % for single 1 ms
    samples on the bundled cells. Faults themselves (a pause) stop an arm at once.

    Returns
    -------
    Replay
    """
    table = PlanTable.of(motion)
    brakes = Brakes.of(scenario)
    rules = _rules(conditions or [], brakes)
    n = faults.runs
    horizon = motion.duration / faults.share.min() + faults.lost_time().max() + 2.0 * motion.duration + 1.0
    steps = int(np.ceil(horizon / step)) + 1
    theta, s, sd = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
    clock = np.ones((n, 2), dtype=bool)
    states_s, states_sd = [s.copy()], [sd.copy()]
    waits, stops = np.zeros((n, 2)), np.zeros((n, 2), dtype=int)
    was_braking = np.zeros((n, 2), dtype=bool)
    for k in range(1, steps):
        rate = faults.rate((k - 1) * step)
        limit, ceiling = _limits(rules, brakes, s)
        moving = sd > 0.0
        theta, s, sd, clock, braking = _step(table, brakes, theta, s, sd, clock, rate, limit, ceiling, step)
        stops += braking & moving & ~was_braking
        was_braking = braking & moving
        # Standing off its clock with a wait point ahead and no fault holding it: waiting for a handshake.
        waits += step * ((sd == 0.0) & ~clock & np.isfinite(limit) & (rate > 0.0))
        states_s.append(s.copy())
        states_sd.append(sd.copy())
        if np.all(s >= 1.0 - DONE):
            break
    return _finish(scenario, step, np.array(states_s), np.array(states_sd), waits, stops)


#: An arm within this of s = 1 has arrived (the plan tables end there to rounding).
DONE = 1e-9


def _rules(conditions: list[Handshake], brakes: Brakes) -> list[tuple[FloatArray, FloatArray, FloatArray]]:
    """Per arm (0, 1): wait points (h,), the other arm's positions to reach (h,), and stopping curves (h, G)."""
    rules = []
    for arm in (1, 2):
        mine = [c for c in conditions if c.waiting == arm]
        curves = np.array([brakes.stopping_curve(arm - 1, c.wait_s) for c in mine]).reshape(len(mine), len(brakes.grid))
        rules.append((np.array([c.wait_s for c in mine]), np.array([c.passed_s for c in mine]), curves))
    return rules


def _limits(
    rules: list[tuple[FloatArray, FloatArray, FloatArray]], brakes: Brakes, s: FloatArray
) -> tuple[FloatArray, Callable[[FloatArray], FloatArray]]:
    """Nearest unmet wait point ahead of each arm (``inf``: none), (n, 2), and the rate ceiling it sets at any ``s``."""
    limit = np.full(s.shape, np.inf)
    chosen = np.full(s.shape, -1)
    for arm, (wait, passed, _) in enumerate(rules):
        if not len(wait):
            continue
        unmet = s[:, 1 - arm, None] < passed[None, :]
        ahead = wait[None, :] >= s[:, arm, None] - 1e-9
        candidates = np.where(unmet & ahead, wait[None, :], np.inf)
        limit[:, arm] = candidates.min(axis=1)
        chosen[:, arm] = np.where(np.isfinite(limit[:, arm]), candidates.argmin(axis=1), -1)

    def ceiling(at: FloatArray) -> FloatArray:
        top = np.full(at.shape, np.inf)
        last = len(brakes.grid) - 1
        for arm, (_, _, curves) in enumerate(rules):
            active = chosen[:, arm] >= 0
            if not active.any():
                continue
            x = np.clip(at[active, arm], 0.0, 1.0) * last
            g = np.minimum(np.floor(x).astype(int), last - 1)
            rows = curves[chosen[active, arm]]
            # The curve falls with s: its value at the cell's far end is a safe ceiling inside the cell.
            top[active, arm] = rows[np.arange(len(g)), g + 1]
        return top

    return limit, ceiling


def _step(
    table: PlanTable,
    brakes: Brakes,
    theta: FloatArray,
    s: FloatArray,
    sd: FloatArray,
    clock: NDArray[np.bool_],
    rate: FloatArray,
    limit: FloatArray,
    ceiling: Callable[[FloatArray], FloatArray],
    step: float,
) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.bool_], NDArray[np.bool_]]:
    """One simulation step of every run: on the clock, catching up to it, or braking for a wait point."""
    decel = np.column_stack([brakes.deceleration(i, s[:, i], sd[:, i]) for i in range(2)])
    ahead = theta + rate * step
    s_clock, sd_clock = _on_plan(table, ahead, rate)
    # Off the clock: accelerate at D toward the plan's rate at this s, and rejoin the clock on reaching it.
    target = _on_plan(table, _plan_time(table, s), rate)[1]
    sd_free = np.minimum(sd + decel * step, target)
    s_free = s + 0.5 * (sd + sd_free) * step
    rejoin = ~clock & (sd + decel * step >= target)
    s_next, sd_next = np.where(clock, s_clock, s_free), np.where(clock, sd_clock, sd_free)
    safe = (sd_next <= ceiling(s_next)) & (s_next <= limit)
    sd_brake = np.maximum(sd - decel * step, 0.0)
    s_brake = np.minimum(s + 0.5 * (sd + sd_brake) * step, np.maximum(limit, s))
    s_new, sd_new = np.where(safe, s_next, s_brake), np.where(safe, sd_next, sd_brake)
    clock_new = (clock | rejoin) & safe
    theta_new = np.where(clock & safe, ahead, np.where(clock_new, _plan_time(table, s_new), theta))
    return theta_new, np.minimum(s_new, 1.0), sd_new, clock_new, ~safe


def _on_plan(table: PlanTable, theta: FloatArray, rate: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Planned ``s`` at clock ``theta`` and the rate at clock rate ``rate``, each (n, 2)."""
    s = np.column_stack([np.interp(theta[:, i], table.t, table.s[:, i]) for i in range(2)])
    sd = np.column_stack([np.interp(theta[:, i], table.t, table.sd[:, i]) for i in range(2)])
    return s, sd * rate


def _plan_time(table: PlanTable, s: FloatArray) -> FloatArray:
    """Last plan time each arm is at ``s`` (n, 2), s: an arm rejoining its clock skips a planned rest there,
    which the handshake it stopped for has replaced (a planned start delay would otherwise be waited twice)."""
    return np.column_stack([np.clip(table.last(i, s[:, i]), 0.0, table.t[-1]) for i in range(2)])


def _finish(
    scenario: Scenario, step: float, s: FloatArray, sd: FloatArray, waits: FloatArray, stops: NDArray[np.int_]
) -> Replay:
    t: FloatArray = step * np.arange(len(s), dtype=float)
    at_goal = np.all(s >= 1.0 - DONE, axis=2)
    done = np.where(at_goal.any(axis=0), t[np.argmax(at_goal, axis=0)], np.inf)
    # Clearance on the exact geometry every other step (2 ms at the default step): the arms move little between.
    sampled = s[::2]
    margin = scenario.margin(sampled[..., 0], sampled[..., 1]).min(axis=0)
    return Replay(t, s, sd, margin + scenario.clearance, done, waits, stops)


def interlock_handshakes(chart: CoordinationChart, motion: Motion, first: int) -> list[Handshake]:
    """Today's practice as one handshake: the other arm waits at its zone's entry until ``first`` has left its own.

    The zones are :func:`~schedule.baselines.shared_zones` (the projections of
    every chart obstacle), so the one quadrant this forbids encloses every
    obstacle; empty on a free chart.
    """
    zones = shared_zones(chart)
    if zones is None:
        return []
    return [_handshake(PlanTable.of(motion), 1 - first, zones[1 - first][0], zones[first][1])]


def practice(scenario: Scenario, chart: CoordinationChart) -> tuple[Motion, list[Handshake]]:
    """Today's practice: each arm on its own time-optimal law, one interlock handshake, the faster leader on time.

    Unlike the interlock baseline's plan, the waiting arm has no timed rest:
    it stops at its zone's entry only while the other arm has not left its own.
    """
    laws = arm_profiles(scenario).laws
    motion = IndependentMotion(laws)
    options = [interlock_handshakes(chart, motion, first) for first in (0, 1)]
    times = [replay(scenario, motion, Faults.none(), rule).cycle_time[0] for rule in options]
    return motion, options[int(np.argmin(times))]


def parse_delay(text: str) -> tuple[int, float]:
    """``"robot2:0.2"`` -> ``(1, 0.2)``: the arm (0 or 1) and its late start, s.

    Raises
    ------
    ValueError
        Not ``robot1:SECONDS`` or ``robot2:SECONDS`` with finite seconds >= 0.
    """
    robot, _, seconds = text.partition(":")
    try:
        delay = float(seconds)
    except ValueError:
        delay = np.nan
    if robot not in ("robot1", "robot2") or not (np.isfinite(delay) and delay >= 0.0):
        raise ValueError(f"--delay must look like robot2:0.2 (robot1 or robot2, seconds >= 0), got {text!r}")
    return int(robot[-1]) - 1, delay


def replay_command(
    scenario: Scenario | str | Path, out: Path, delays: list[tuple[int, float]], with_handshakes: bool
) -> tuple[str, list[Path]]:
    """``coordchart replay``: solve, replay under late starts, write the replayed ``trajectory.csv``.

    Returns
    -------
    message, written
        One line with the clearance and the cycle time, and the files written.
    """
    from schedule.export import commit_all, trajectory_writer
    from schedule.solve import solve

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    result = solve(scenario)
    faults = Faults.none()
    for arm, delay in delays:
        faults.delay[0, arm] = delay
    conditions = handshakes(result.chart, result.best.motion) if with_handshakes else None
    run = replay(scenario, result.best.motion, faults, conditions)
    written = commit_all([(out / "trajectory.csv", trajectory_writer(run.trajectory(scenario)))])
    late = ", ".join(f"robot{arm + 1} {delay:g} s late" for arm, delay in delays) or "on time"
    mode = f"with {len(conditions)} handshakes" if conditions is not None else "timed"
    safe = "clear" if run.min_clearance[0] >= scenario.clearance else "COLLIDES"
    message = (
        f"{scenario.name}: {result.method} replayed {mode}, {late}: cycle time {run.cycle_time[0]:.4f} s "
        f"(plan {result.duration:.4f} s), min clearance {run.min_clearance[0]:.4g} "
        f"(required {scenario.clearance:g}, {safe}), waits {run.waits[0, 0]:.3f} s / {run.waits[0, 1]:.3f} s"
    )
    return message, written


def execution_row(result: Result) -> str:
    """One ``make bench`` row: the plan, its margin, and its cycle times replayed with handshakes and as practice.

    Each runs on time and with either arm 100 ms late; practice is :func:`practice`.
    """
    faults = Faults(np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.1]]), np.ones((3, 2)), np.zeros((3, 2, 0, 2)))
    motion = result.best.motion
    conditions = handshakes(result.chart, motion)
    guarded = replay(result.scenario, motion, faults, conditions).cycle_time
    own, rule = practice(result.scenario, result.chart)
    baseline = replay(result.scenario, own, faults, rule).cycle_time
    cells = " | ".join(f"{v:.4f}" for v in (*guarded, *baseline))
    margin = 1000 * result.timing_margin
    return f"| {result.scenario.name} | {motion.duration:.4f} | {margin:.4f} | {len(conditions)} | {cells} |"
