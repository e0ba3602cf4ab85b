"""Schedules that survive a real cell: timing margin, position-based handshakes, replay under timing faults.

A timed schedule is safe only while both arms run on time. Three tools:

- :func:`timing_margin`: how late or early each arm may run, independently,
  before the cell loses its clearance;
- :func:`handshakes`: wait conditions on positions ("robot 2 does not pass
  ``s2 = b`` until robot 1 has reached ``s1 >= a``") that make *every*
  monotone execution respecting them collision-free, whatever the timing;
- :func:`replay`: a simulator of both arms under injected faults (late start,
  pauses, an arm slowed to a share of its speed), timed or with handshakes;
- :func:`handshake_plan`: the plan to run with handshakes, which on time
  never waits for one.

Handshakes cannot be free on time for a minimum-time plan. A waiting arm
knows only whether the other arm has passed its position, so it cannot tell
"on time" from "paused for good just short of it" (the leader paused, the
follower late enough to arrive after it), and must be able to stop before
the obstacle in both. Where the plan runs the following arm closer to a
chart obstacle than its stopping distance (a minimum-time plan does at its
critical passages: its timing margin is a few microseconds), it must
therefore brake on time too: no set of position conditions is both safe for
every timing and free on time there. :func:`replay` measures what the
braking costs (tests/test_execution.py shows such an instant on every
bundled cell). :func:`handshake_plan` puts that braking into the plan
itself: run with its handshakes it never waits on time, and its duration
over the minimum-time plan's is the price of safety under any timing.

Replayed arms stay within their joint limits: each runs its planned law on
its own clock, whose rate changes only as fast as the limits allow
(:class:`Clocks`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from coordchart.chart.coordination import CoordinationChart
from coordchart.chart.errors import PlanningError
from coordchart.chart.scenario import Scenario, load_scenario
from coordchart.chart.types import FloatArray
from coordchart.schedule.baselines import arm_profiles, shared_zones
from coordchart.schedule.motion import ClockedMotion, IndependentMotion, Motion, Trajectory, joint_motion
from numpy.typing import NDArray

if TYPE_CHECKING:
    from coordchart.schedule.result import Result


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
    sdd : ndarray, shape (n, 2)
        ``d2s/dt2``, 1/s^2.
    """

    t: FloatArray
    s: FloatArray
    sd: FloatArray
    sdd: FloatArray

    @classmethod
    def of(cls, motion: Motion, step: float = TABLE_STEP) -> PlanTable:
        """Tabulate ``motion.progress`` (works for independent laws and for curves alike)."""
        t = np.linspace(0.0, motion.duration, max(int(np.ceil(motion.duration / step)), 2) + 1)
        s, sd, sdd = motion.progress(t)
        return cls(t, np.maximum.accumulate(s, axis=0), sd, sdd)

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
        quadrant, so on time the waiting arm slows or stops here; below the
        arm's stopping time it still slows here (see the module's docstring).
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
    obstacles = chart.occupancy(cells2=cells, conservative=True, cells1=cells)
    blocked = ndimage.binary_dilation(obstacles, iterations=HANDSHAKE_PAD)
    labels, count = ndimage.label(blocked)
    found: list[Handshake] = []
    for component in range(1, count + 1):
        mine = labels == component
        first = _passes_first(mine & obstacles, table)
        # Robot 2 first is robot 1 first on the transposed raster with the arms exchanged.
        raster, waiting = (mine, 1) if first == 0 else (mine.T, 0)
        found.extend(_handshake(table, waiting, *corner) for corner in _staircase(raster, pairs))
    return found


def _passes_first(mine: NDArray[np.bool_], table: PlanTable) -> int:
    """Which arm (0 or 1) the plan lets pass this raster obstacle first, by a vote of its cells.

    A cell lies above-left of the plan (robot 1 first) when, while robot 1 is
    at the cell's ``s1``, robot 2 stays below it, and below-right when robot 2
    is already beyond it. A minimum-time plan grazes its obstacles, so it may
    cross a cell of the raster or of its padding (neither side): those cells
    do not vote, and no single cell decides.
    """
    n1, n2 = mine.shape
    i, j = np.nonzero(mine)
    a, b = (i + 0.5) / n1, (j + 0.5) / n2
    first = np.clip(np.searchsorted(table.s[:, 0], a, side="left"), 0, len(table.t) - 1)
    last = np.clip(np.searchsorted(table.s[:, 0], a, side="right") - 1, 0, len(table.t) - 1)
    # Robot 2's positions from the first to the last instant robot 1 is at a (a stretch if robot 1 waits there).
    low = np.minimum(table.s[first, 1], table.s[last, 1])
    high = np.maximum(table.s[first, 1], table.s[last, 1])
    robot1_first, robot2_first = int((b > high).sum()), int((b < low).sum())
    return 0 if robot1_first >= robot2_first else 1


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


#: Share of the limits :func:`handshake_plan`'s run brakes and speeds up at (its stopping curves a little less,
#: as in every replay): below :data:`CURVE_SHARE`, so that a replay of the plan with its handshakes, whose clocks
#: may brake at :data:`CLOCK_SHARE` on top of the plan's own braking, finds it slow enough wherever it checks.
PLAN_SHARE = 0.8


@dataclass(frozen=True)
class HandshakePlan:
    """A plan whose arms meet every handshake on time without having to brake for it.

    Parameters
    ----------
    motion : ClockedMotion
        The chosen plan as run with handshakes on time.
    conditions : list of Handshake
        The chosen plan's handshakes (same positions), timed on this plan.
    """

    motion: ClockedMotion
    conditions: list[Handshake]


def handshake_plan(scenario: Scenario, chart: CoordinationChart, motion: Motion, pairs: int = PAIRS) -> HandshakePlan:
    """The plan as its arms run it on time with its handshakes: slowed only where a wait point needs it.

    A minimum-time plan cannot meet its handshakes on time for free (module
    docstring): before a wait point whose condition is not yet met, the
    waiting arm must already be slow enough to stop there. This plan is that
    run, from :func:`replay` on time, its clocks at :data:`PLAN_SHARE` of
    the limits; each arm is its planned law on a
    clock (:class:`~coordchart.schedule.motion.ClockedMotion`), so it keeps every
    joint limit. Run with the same handshakes it never waits: wherever the
    arm must be able to stop it already is, by a margin. Its duration is what
    safety under any timing costs on time.

    Parameters
    ----------
    scenario : Scenario
    chart : CoordinationChart
    motion : Motion
        The plan, usually the fastest verified schedule.
    pairs : int
        Handshakes per chart obstacle (:func:`handshakes`).

    Returns
    -------
    HandshakePlan
        Not yet verified: :func:`coordchart.schedule.solve.solve` verifies it like every schedule.

    Raises
    ------
    PlanningError
        If the run does not finish (the handshakes deadlock).
    """
    conditions = handshakes(chart, motion, pairs)
    # The stopping curves stay below what the clocks can brake, in the same ratio as a replay's own.
    curves = PLAN_SHARE * CURVE_SHARE / CLOCK_SHARE
    run = replay(scenario, motion, Faults.none(), conditions, curve_share=curves, clock_share=PLAN_SHARE)
    if not np.isfinite(run.cycle_time[0]):
        raise PlanningError("the schedule's handshakes do not let both arms finish")
    steps = round(run.cycle_time[0] / REPLAY_STEP) + 1
    clocked = ClockedMotion(motion, REPLAY_STEP, run.theta[:steps, 0], run.rate[:steps, 0], float(run.cycle_time[0]))
    table = PlanTable.of(clocked)
    return HandshakePlan(clocked, [_handshake(table, c.waiting - 1, c.wait_s, c.passed_s) for c in conditions])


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
        in a pause an arm brakes to rest within its limits and stays there (see :func:`replay`).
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
    s : ndarray, shape (m, n, 2)
        Each arm's progress in each run.
    theta, rate : ndarray, shape (m, n, 2)
        Each arm's plan clock (the plan time it has reached, s) and its rate ``dtheta/dt``; over each step the
        rate changes linearly (:class:`Clocks`).
    clocks : Clocks
        The plan the runs re-timed.
    min_clearance : ndarray, shape (n,)
        Least distance between link surfaces in each run, length unit (exact geometry at every other step).
    cycle_time : ndarray, shape (n,)
        Time until both arms are at rest at s = 1, s (``inf``: not within the horizon).
    waits : ndarray, shape (n, 2)
        Time each arm stood still at a handshake, s.
    stops : ndarray of int, shape (n, 2)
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

    def trajectory(self, scenario: Scenario, run: int = 0) -> Trajectory:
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
        change = np.vstack([np.zeros((1, 2)), np.diff(c, axis=0) / step])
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
    velocity, acceleration : ndarray, shape (K, 2, 2)
        The plan's joint rates (rad/s) and accelerations (rad/s^2) at the table times (index, arm, joint).
    speed : ndarray, shape (K, 2, 2)
        Largest ``|v_j|`` over the plan times one replay step may cover from
        each table time (index, arm, joint), rad/s.
    push, pull : ndarray, shape (K, 2, 2)
        Largest and least ``a_j sgn v_j`` over the same window, rad/s^2.
    limit : ndarray, shape (2, 2)
        Acceleration limit of arm, joint, rad/s^2.
    rest_end : ndarray of int, shape (K, 2)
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
    def of(cls, scenario: Scenario, motion: Motion, step: float = REPLAY_STEP) -> Clocks:
        table = PlanTable.of(motion)
        _, v, a = joint_motion(scenario, table.s, table.sd, table.sdd)
        v, a = v.reshape(-1, 2, 2), a.reshape(-1, 2, 2)
        speed, push, pull = _interval_extremes(scenario, motion, table, np.abs(v), a * np.sign(v))
        # One replay step advances a clock by at most one step of plan time (c <= 1): the window ahead.
        width = int(np.ceil(step / (table.t[1] - table.t[0]))) + 2
        speed, push, pull = _ahead(speed, width, np.max), _ahead(push, width, np.max), _ahead(pull, width, np.min)
        limit = np.array([np.asarray(arm.acceleration_limit, dtype=float) for arm in scenario.arms])
        return cls(table, v, a, np.maximum(speed, 1e-12), push, pull, limit, _rest_ends(table.s))

    def joint_rates(self, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The plan's joint rates and accelerations at each arm's plan time ``theta`` (m, 2), each (m, 4)."""
        read = [
            np.column_stack([np.interp(theta[:, i], self.table.t, values[:, i, j]) for i in range(2) for j in range(2)])
            for values in (self.velocity, self.acceleration)
        ]
        return read[0], read[1]

    def rate_change(self, k: NDArray[np.int_], c: FloatArray, share: float) -> tuple[FloatArray, FloatArray]:
        """Least and largest ``dc/dt`` (1/s^2) at table indices ``k`` and clock rates ``c`` (each (n, 2)).

        Within ``share`` of every joint's limit over the window ahead; the least is <= 0 <= the largest.
        """
        arms = np.arange(2)
        limit = share * self.limit[None, :, :]
        speed, c2 = self.speed[k, arms], (c * c)[..., None]
        low = -((limit + c2 * self.pull[k, arms]) / speed).min(axis=-1)
        high = ((limit - c2 * self.push[k, arms]) / speed).min(axis=-1)
        return np.minimum(low, 0.0), np.maximum(high, 0.0)

    def fastest_next_rate(self, k: NDArray[np.int_], c: FloatArray, step: float, share: float) -> FloatArray:
        """Largest rate (n, 2) one step of constant ``dc/dt`` can reach from ``c`` within ``share`` of the limits.

        The rise ``dc/dt = (x - c) / step`` must stay under the bound at the
        rate reached, ``(L_j - x^2 p_j) / |v_j|`` for every joint whose plan
        pushes (``p_j = a_j sgn v_j > 0``; the others allow more as ``c``
        grows): the positive root of ``(p_j / |v_j|) x^2 + x / step = c / step + L_j / |v_j|``.
        """
        arms = np.arange(2)
        limit, speed, push = share * self.limit[None, :, :], self.speed[k, arms], self.push[k, arms]
        gain = np.maximum(push, 0.0) / speed
        total = c[..., None] / step + limit / speed
        root = 2.0 * total / (1.0 / step + np.sqrt(1.0 / step**2 + 4.0 * gain * total))
        return root.min(axis=-1)

    def stopping_curve(self, arm: int, stop: int, share: float = CURVE_SHARE) -> FloatArray:
        """Fastest clock rate at each table index from which arm ``arm`` stops by index ``stop``, shape (K,).

        Integrated backward from rest: ``d(c^2)/dtheta = -2 D`` with ``D`` the
        braking :meth:`rate_change` allows at ``share`` of the
        limits, the least at a step's two rates and two ends, so the curve
        errs on the slow side. ``inf``
        where it exceeds 1 (the clock never runs faster), 0 beyond ``stop``.
        """
        dt = float(self.table.t[1] - self.table.t[0])
        curve = np.zeros(len(self.table.t))
        curve[:stop] = np.inf
        # A plain loop over Python floats: the integration is sequential, and numpy per step would dominate.
        speed, pull = self.speed[:, arm].tolist(), self.pull[:, arm].tolist()
        limit = (share * self.limit[arm]).tolist()
        last = len(speed) - 1

        def brake(k: int, rate: float) -> float:
            ends = (k, min(k + 1, last))
            return min((limit[j] + rate * rate * pull[e][j]) / speed[e][j] for e in ends for j in (0, 1))

        rate = 0.0
        for k in range(stop - 1, -1, -1):
            guess = (rate * rate + 2.0 * max(brake(k, rate), 0.0) * dt) ** 0.5
            # D moves with c^2 either way (the sign of a_j sgn v_j): the lesser at the step's two rates.
            rate = (rate * rate + 2.0 * max(min(brake(k, rate), brake(k, guess)), 0.0) * dt) ** 0.5
            if rate > 1.0:
                break
            curve[k] = rate
        return curve


#: Plan time either side of a knot at which :func:`_interval_extremes` reads the plan, s.
KNOT_SIDE = 1e-9


def _interval_extremes(
    scenario: Scenario, motion: Motion, table: PlanTable, speed: FloatArray, signed: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Largest ``|v_j|``, largest and least ``a_j sgn v_j`` over each table time and the interval after it.

    ``speed`` and ``signed`` are the values at the table times (K, 2, 2). A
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
    v, a = v.reshape(-1, 2, 2), a.reshape(-1, 2, 2)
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
    moves = np.vstack([s[1:] > s[:-1], np.ones((1, 2), dtype=bool)])
    index = np.where(moves, np.arange(len(s))[:, None], len(s) - 1)
    return np.minimum.accumulate(index[::-1], axis=0)[::-1]


def replay(
    scenario: Scenario,
    motion: Motion,
    faults: Faults,
    conditions: list[Handshake] | None = None,
    step: float = REPLAY_STEP,
    curve_share: float = CURVE_SHARE,
    clock_share: float = CLOCK_SHARE,
) -> Replay:
    """Run both arms under timing faults, timed (``conditions=None``) or with handshakes, all runs at once.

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

    Returns
    -------
    Replay
    """
    clocks = Clocks.of(scenario, motion, step)
    rules = _rules(conditions or [], clocks, curve_share)
    table = clocks.table
    n = faults.runs
    horizon = motion.duration / faults.share.min() + 2.0 * faults.lost_time().max() + 2.0 * motion.duration + 1.0
    # The plan starts at rest, where the clock's rate moves no joint: it starts at the fault's rate.
    theta, c = np.zeros((n, 2)), faults.rate(0.0)
    states = [_positions(table, theta)]
    clock_states = [(theta, c)]
    waits, stops = np.zeros((n, 2)), np.zeros((n, 2), dtype=int)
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
    return _finish(scenario, clocks, step, recorded, (theta_all, rate_all), waits, stops)


#: An arm within this of s = 1 has arrived (the plan tables end there to rounding).
DONE = 1e-9


@dataclass(frozen=True)
class _Rule:
    """One arm's handshakes: wait points (h,), the other arm's positions to reach (h,), the plan time it must
    not pass at each (h,), s, its stopping curves (h, K) and the table's time step, s."""

    wait: FloatArray
    passed: FloatArray
    stop: FloatArray
    curves: FloatArray
    spacing: float


def _rules(conditions: list[Handshake], clocks: Clocks, share: float) -> list[_Rule]:
    """Per arm (0, 1), its handshakes with the stopping curves of their wait points."""
    rules = []
    for arm in (1, 2):
        mine = [c for c in conditions if c.waiting == arm]
        # The last plan time at the wait point: the clock may run through a planned rest there.
        wait = np.array([c.wait_s for c in mine])
        stop = np.minimum(clocks.table.last(arm - 1, wait), clocks.table.t[-1])
        spacing = float(clocks.table.t[1] - clocks.table.t[0])
        index = np.floor(stop / spacing + 1e-9).astype(int)
        curves = np.zeros((len(mine), len(clocks.table.t)))
        for row, i in enumerate(index):
            curves[row] = clocks.stopping_curve(arm - 1, int(i), share)
        rules.append(_Rule(wait, np.array([c.passed_s for c in mine]), index * spacing, curves, spacing))
    return rules


def _guard(rules: list[_Rule], s: FloatArray) -> tuple[FloatArray, Callable[[FloatArray], FloatArray]]:
    """The plan time each arm must not pass for the nearest unmet wait point ahead (``inf``: none), (n, 2),
    and the clock-rate ceiling that sets at any plan times (n, 2)."""
    stop = np.full(s.shape, np.inf)
    chosen = np.full(s.shape, -1)
    for arm, rule in enumerate(rules):
        if not len(rule.wait):
            continue
        unmet = s[:, 1 - arm, None] < rule.passed[None, :]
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
    :meth:`Clocks.rate_change`; where the step would leave the rate above the
    stopping curve one more step on (or pass the wait point), the arm brakes
    as hard as the limits allow instead. Returns the new clock and its rate.
    """
    spacing = clocks.table.t[1] - clocks.table.t[0]
    k = np.clip((theta / spacing).astype(int), 0, len(clocks.table.t) - 1)
    change = _rate_change(clocks, k, c, rate, step, share)
    low = _rate_change(clocks, k, c, np.zeros_like(c), step, share)
    c_next = np.maximum(c + change * step, 0.0)
    theta_next = theta + 0.5 * (c + c_next) * step
    # The ceiling is read a step further on: the next check comes only after the next step, by which time a
    # steep curve has fallen further than the clock can brake in it (fuzz case 9097: a late partner, and the
    # arm reached its wait point at 0.19 of its rate, the clamp stopping it at 5.8 times its limit).
    braking = (c_next > ceiling(theta_next + c_next * step)) | (theta_next > stop)
    c_next = np.where(braking, np.maximum(c + low * step, 0.0), c_next)
    # The clamp is the guarantee (an arm never passes its wait point); the curves keep it from binding.
    theta_next = np.minimum(theta + 0.5 * (c + c_next) * step, np.minimum(stop, clocks.table.t[-1]))
    return theta_next, c_next


def _rate_change(
    clocks: Clocks, k: NDArray[np.int_], c: FloatArray, target: FloatArray, step: float, share: float
) -> FloatArray:
    """The ``dc/dt`` (n, 2) of one step from rate ``c`` toward ``target`` within the limits at both ends of the step.

    The bounds of :meth:`Clocks.rate_change` move with ``c^2``; they are read
    at the rate now and at the rate the first reading reaches, and the
    tighter is kept: over a step between the two the limits then hold. Where
    the second reading allows no rise at all (an arm restarting, at rest,
    where its plan sets off at the full limit: any full step up would
    exceed it), the rise goes to the rate at which the bound still allows it
    (:meth:`Clocks.fastest_next_rate`), or the arm would never restart.
    """
    low, high = clocks.rate_change(k, c, share)
    first = np.clip((target - c) / step, low, high)
    low2, high2 = clocks.rate_change(k, np.maximum(c + first * step, 0.0), share)
    read = np.minimum(high, high2)
    rise = np.maximum((clocks.fastest_next_rate(k, c, step, share) - c) / step, 0.0)
    return np.clip((target - c) / step, np.maximum(low, low2), np.where(read > 0.0, read, np.minimum(high, rise)))


def _skip_rest(clocks: Clocks, theta: FloatArray, now: FloatArray) -> FloatArray:
    """Each arm in a planned rest skips it up to plan time ``now`` ((n, 2), s): its position does not change,
    and the plan is at rest at both ends, so its joints stay within their limits."""
    spacing = clocks.table.t[1] - clocks.table.t[0]
    k = np.clip((theta / spacing).astype(int), 0, len(clocks.table.t) - 1)
    end = clocks.table.t[np.take_along_axis(clocks.rest_end, k, axis=0)]
    return np.maximum(theta, np.minimum(end, now))


def _planned_positions(motion: Motion, theta: FloatArray) -> FloatArray:
    """``s`` (m, n, 2) of each arm where the plan itself has it at its clock ``theta`` (m, n, 2), s.

    The runs steer by the plan's table (:func:`_positions`), whose linear
    reading is off by up to ~1e-8 of ``s`` where the path acceleration is
    large; the recorded runs read the plan exactly, or second differences of
    the exported positions would show that as acceleration.
    """
    s = np.empty_like(theta)
    for arm in range(2):
        s[..., arm] = motion.progress(theta[..., arm].ravel())[0][:, arm].reshape(theta.shape[:-1])
    return s


def _positions(table: PlanTable, theta: FloatArray) -> FloatArray:
    """``s`` (n, 2) of arms at plan times ``theta``."""
    return np.column_stack([np.interp(theta[:, i], table.t, table.s[:, i]) for i in range(2)])


def _finish(
    scenario: Scenario,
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
    margin = scenario.margin(sampled[..., 0], sampled[..., 1]).min(axis=0)
    return Replay(t, s, *clocks, plan, margin + scenario.clearance, done, waits, stops)


def interlock_handshakes(chart: CoordinationChart, motion: Motion, first: int) -> list[Handshake]:
    """Today's practice as one handshake: the other arm waits at its zone's entry until ``first`` has left its own.

    The zones are :func:`~coordchart.schedule.baselines.shared_zones` (the projections of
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


#: One parsed command-line fault: the arm (0 or 1) and its numbers (``schedule.cli.parse_fault``).
Fault = tuple[int, tuple[float, ...]]


def command_faults(delays: list[Fault], pauses: list[Fault], slows: list[Fault]) -> Faults:
    """One run of the parsed ``--delay``, ``--pause`` and ``--slow`` faults (``schedule.cli.parse_fault``); repeats of
    ``--delay`` or ``--slow`` for one arm add up and multiply, each ``--pause`` is one more pause."""
    faults = Faults.none()
    for arm, (delay,) in delays:
        faults.delay[0, arm] += delay
    for arm, (share,) in slows:
        faults.share[0, arm] *= share
    per_arm = [[numbers for a, numbers in pauses if a == arm] for arm in (0, 1)]
    table = np.zeros((1, 2, max(len(p) for p in per_arm), 2))
    for arm, listed in enumerate(per_arm):
        if listed:
            table[0, arm, : len(listed)] = listed
    return Faults(faults.delay, faults.share, table)


def describe_faults(delays: list[Fault], pauses: list[Fault], slows: list[Fault]) -> str:
    """The faults in words, for the command's one line (``on time`` when there are none)."""
    words = [f"robot{arm + 1} {d:g} s late" for arm, (d,) in delays]
    words += [f"robot{arm + 1} paused {length:g} s at {at:g} s" for arm, (at, length) in pauses]
    words += [f"robot{arm + 1} at {100 * share:g} % speed" for arm, (share,) in slows]
    return ", ".join(words) or "on time"


def replay_command(
    scenario: Scenario | str | Path,
    out: Path,
    faults: Faults,
    described: str,
    with_handshakes: bool,
    plan_for_handshakes: bool = False,
) -> tuple[str, list[Path]]:
    """``coordchart replay``: solve, replay under the faults, write the replayed ``trajectory.csv``.

    With ``plan_for_handshakes`` the schedule replayed is the handshake plan (:func:`handshake_plan`).

    Returns
    -------
    message, written
        One line with the clearance and the cycle time, and the files written.
    """
    from coordchart.schedule.export import commit_all, trajectory_writer
    from coordchart.schedule.solve import solve

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    result = solve(scenario, handshake_plan=plan_for_handshakes)
    conditions = handshakes(result.chart, result.best.motion) if with_handshakes else None
    run = replay(scenario, result.best.motion, faults, conditions)
    written = commit_all([(out / "trajectory.csv", trajectory_writer(run.trajectory(scenario)))])
    mode = f"with {len(conditions)} handshakes" if conditions is not None else "timed"
    safe = "clear" if run.min_clearance[0] >= scenario.clearance else "COLLIDES"
    message = (
        f"{scenario.name}: {result.method} replayed {mode}, {described}: cycle time {run.cycle_time[0]:.4f} s "
        f"(plan {result.duration:.4f} s), min clearance {run.min_clearance[0]:.4g} "
        f"(required {scenario.clearance:g}, {safe}), waits {run.waits[0, 0]:.3f} s / {run.waits[0, 1]:.3f} s"
    )
    return message, written


def execution_row(result: Result) -> str:
    """One ``make bench`` row: the plan, its margin, and its cycle times replayed with handshakes, as the
    handshake plan (:func:`handshake_plan`) and as practice.

    Each runs on time and with either arm 100 ms late; practice is :func:`practice`. Every cycle time is
    followed by its cost over the minimum-time plan, ms; the handshake plan's on-time run also by its cost
    over the handshake plan itself and its waits.
    """
    faults = Faults(np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.1]]), np.ones((3, 2)), np.zeros((3, 2, 0, 2)))
    motion = result.best.motion
    conditions = handshakes(result.chart, motion)
    guarded = replay(result.scenario, motion, faults, conditions).cycle_time
    ready = handshake_plan(result.scenario, result.chart, motion)
    planned = replay(result.scenario, ready.motion, faults, ready.conditions)
    own, rule = practice(result.scenario, result.chart)
    baseline = replay(result.scenario, own, faults, rule).cycle_time

    def cells(values: FloatArray) -> str:
        return " | ".join(f"{v:.4f} ({1000 * (v - motion.duration):+.0f})" for v in values)

    itself = f"{1000 * (planned.cycle_time[0] - ready.motion.duration):+.0f} ms, {planned.waits[0].sum():.3f} s"
    return (
        f"| {result.scenario.name} | {motion.duration:.4f} | {1000 * result.timing_margin:.4f} | {len(conditions)} "
        f"| {cells(guarded)} | {ready.motion.duration:.4f} | {itself} | {cells(planned.cycle_time)} "
        f"| {cells(baseline)} |"
    )
