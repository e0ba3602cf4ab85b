"""Baseline coordinations: what practice does without a coordination chart.

Each rule returns a complete :class:`~coordchart.schedule.model.motion.Motion` or ``None``
when it gives no collision-free schedule here. All are verified later like
any other candidate. :data:`BASELINES` registers them once, name to rule;
results, the bench and the command line read the names from there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Protocol

import numpy as np

from ...chart.coordination import CoordinationChart
from ...chart.scenario import Scenario
from ...chart.types import FloatArray
from ..checking.acceptance import planning_standoff
from ..model.curves import MonotoneCurve
from ..model.motion import IndependentMotion, Motion
from ..model.timelaw import ArmLaw, TimeLaw
from ..timing.arms import ArmProfiles, arm_law, time_curve

#: Time samples per second used to check a planned motion against the exact slack (link gap minus clearance).
CHECK_RATE = 1000.0
#: Time samples per second of the exact-geometry checks while a delay is bisected.
DELAY_CHECK_RATE = 10000.0
#: Refinement share of the waiting arm's laws in an interlock (practice's baseline, timed to about 0.1 %).
INTERLOCK_CONVERGENCE = 1e-3
#: A least safe delay is bisected to this width, s.
DELAY_TOLERANCE = 1e-6
#: Samples on either side of where the last unsafe delay came closest that a delay is checked at first (0.5 ms at
#: :data:`DELAY_CHECK_RATE`): the unsafe delays of a bisection meet the other arm at nearly the same time.
NEAR_SAMPLES = 5


class OwnLaws(Protocol):
    """Each arm's own law, alone along its path (an :class:`~coordchart.schedule.timing.arms.ArmProfiles`, or
    the jerk-limited ones)."""

    @property
    def laws(self) -> tuple[ArmLaw, ArmLaw]:
        """``s1(t)`` and ``s2(t)``, each from rest to rest."""
        ...


def least_slack(scenario: Scenario, motion: Motion, rate: float = CHECK_RATE) -> float:
    """Least slack (link gap minus clearance) over the motion, sampled at ``rate`` per second."""
    return _least_slack_at(scenario, motion, np.linspace(0.0, motion.duration, max(int(motion.duration * rate), 2) + 1))


def _ordered(first: int, lead: ArmLaw, follow: ArmLaw) -> IndependentMotion:
    return IndependentMotion((lead, follow) if first == 0 else (follow, lead))


def screened_delay(chart: CoordinationChart, laws: tuple[ArmLaw, ArmLaw], first: int) -> float:
    """Least delay of the other arm that the chart, read conservatively between its columns, calls safe, s.

    The least ``d >= 0`` outside every open interval of :func:`unsafe_delays`
    (robot 2's delay when ``first`` is 0; robot 1's, the intervals mirrored, when it is 1).
    """
    unsafe = unsafe_delays(chart, laws)
    if first == 1:
        unsafe = [(-end, -start) for start, end in unsafe]
    delay = 0.0
    for start, end in sorted(unsafe):
        if start >= delay:
            break
        delay = max(delay, end)
    return delay


@dataclass(frozen=True)
class UnsafeBoxes:
    """The chart screen as boxes: robot 1 within a span of columns while robot 2 is in a collision interval.

    Box ``b`` is ``[s1_low, s1_high] x [s2_low, s2_high]``: robot 1 between
    columns ``k`` and ``k + 1``, robot 2 inside a collision interval of
    either column (the chart read conservatively between its columns). The
    arms meet in it exactly when robot 2's start delay after robot 1 lies in
    ``(delay_low, delay_high)``.

    Parameters
    ----------
    s1_low, s1_high, s2_low, s2_high : ndarray, shape (b,)
        The box's sides, normalized arc length.
    delay_low, delay_high : ndarray, shape (b,)
        Its open interval of unsafe delays, s (either end may be infinite).
    """

    s1_low: FloatArray
    s1_high: FloatArray
    s2_low: FloatArray
    s2_high: FloatArray
    delay_low: FloatArray
    delay_high: FloatArray


def unsafe_boxes(chart: CoordinationChart, laws: tuple[ArmLaw, ArmLaw]) -> UnsafeBoxes:
    """The chart's boxes and their unsafe delays of robot 2 after robot 1, for arms on ``laws`` (see
    :func:`unsafe_delays`)."""
    arrive1 = laws[0].times_at(chart.s1)
    arrive1[0] = -np.inf
    last = chart.columns - 1
    spans = [(k, k + 1, np.concatenate(chart.intervals[k : k + 2])) for k in range(last)]
    spans.append((last, last, chart.intervals[-1]))
    rows = []
    for k, k_next, intervals in spans:
        after = np.inf if k == k_next else arrive1[k_next]
        for lo, hi in intervals.reshape(-1, 2):
            rows.append((chart.s1[k], chart.s1[k_next], lo, hi, arrive1[k], after))
    # Columns: the box's sides, robot 1's arrival at its first column and at the column after it.
    table = np.array(rows, dtype=float).reshape(-1, 6)
    # Robot 2's arrivals at every interval end at once: the delays are robot 1's times less them.
    low, high = _arrivals(laws[1], table[:, 2]), _arrivals(laws[1], table[:, 3])
    s1_low, s1_high, s2_low, s2_high, first, after = table.T
    return UnsafeBoxes(s1_low, s1_high, s2_low, s2_high, first - high, after - low)


def unsafe_delays(chart: CoordinationChart, laws: tuple[ArmLaw, ArmLaw]) -> list[tuple[float, float]]:
    """Open intervals of robot 2's start delay after robot 1 (s, either sign) the chart calls unsafe.

    From the arrival-time tables, read conservatively between the chart's
    columns: robot 1 is between columns ``k`` and ``k + 1`` from ``A =
    t1(s1_k)`` to ``B = t1(s1_{k+1})``; robot 2 is inside a collision interval
    ``[lo, hi]`` of either column from ``L = t2(lo)`` to ``H = t2(hi)``.
    Delaying robot 2 by ``d`` (robot 1 by ``-d`` if negative) collides for
    ``d`` in ``(A - H, B - L)``. An arm rests at ``s = 0`` before it starts and
    at ``s = 1`` after it ends: robot 1's first span starts at minus infinity,
    its last column lasts to plus infinity, and so do robot 2's intervals that
    reach 0 or 1.
    """
    boxes = unsafe_boxes(chart, laws)
    return [(float(a), float(b)) for a, b in zip(boxes.delay_low, boxes.delay_high, strict=True)]


def _arrivals(law: ArmLaw, s: FloatArray) -> FloatArray:
    """First time the law reaches each ``s``; ``-inf`` at ``s = 0`` and ``+inf`` at ``s = 1`` (it rests there)."""
    times = law.times_at(s)
    return np.where(s <= 0.0, -np.inf, np.where(s >= 1.0, np.inf, times))


def min_delay(scenario: Scenario, chart: CoordinationChart, profiles: OwnLaws, first: int) -> Motion | None:
    """Robot ``first`` runs its own optimal motion; the other the same, the least safe delay later.

    The delay the chart screen calls safe is confirmed on the exact geometry,
    then the least exactly safe delay below it is bisected to
    :data:`DELAY_TOLERANCE`. Each exact check covers only the time window in
    which the leading arm is inside the shared zone, and a delay is first
    checked at the few of its samples around where the last unsafe one came
    closest: an unsafe one is mostly found there, a safe one is checked whole.
    The chosen motion is verified whole later, like every candidate.
    """
    lead, follow = profiles.laws[first], profiles.laws[1 - first]
    zones = shared_zones(chart)
    if zones is None:
        return _ordered(first, lead, follow)
    lead_window = (lead.time_at(zones[first][0]), lead.time_at(zones[first][1]))
    follow_window = (follow.time_at(zones[1 - first][0]), follow.time_at(zones[1 - first][1]))

    def motion(delay: float) -> IndependentMotion:
        return _ordered(first, lead, follow.delayed(delay))

    standoff = planning_standoff(scenario)
    closest: list[float] = []  # when the last delay found unsafe came closest, s

    def clear(delay: float) -> bool:
        # The arms can meet only while both are in their zones.
        start, end = max(lead_window[0], follow_window[0] + delay), min(lead_window[1], follow_window[1] + delay)
        if end <= start:
            return True
        times = np.linspace(start, end, max(int((end - start) * DELAY_CHECK_RATE), 2) + 1)
        delayed = motion(delay)
        # A nearby delay is unsafe where the last unsafe one was: a few of its own samples there settle it.
        if closest and _least_slack_at(scenario, delayed, _around(times, closest[0])) < standoff:
            return False
        slack = scenario.slack(*delayed.progress(times)[0].T)
        if slack.min() >= standoff:
            return True
        closest[:] = [times[np.argmin(slack)]]
        return False

    safe = screened_delay(chart, profiles.laws, first)
    if not np.isfinite(safe):
        return None
    step = 2.0 * max(lead.duration, follow.duration) / (chart.columns - 1)
    # The screen is conservative between columns: settle upward if it was not, then step down to a bracket.
    while not clear(safe):
        safe += step
        if safe > lead.duration:
            return None
    unsafe = max(safe - step, 0.0)
    while unsafe > 0.0 and clear(unsafe):
        safe, unsafe = unsafe, max(unsafe - step, 0.0)
    if unsafe == 0.0 and clear(0.0):
        return motion(0.0)
    return motion(_least(clear, unsafe, safe))


def _around(times: FloatArray, at: float) -> FloatArray:
    """The :data:`NEAR_SAMPLES` of ``times`` (sorted) on either side of ``at``."""
    k = int(np.searchsorted(times, at))
    return times[max(k - NEAR_SAMPLES, 0) : k + NEAR_SAMPLES]


def _least_slack_at(scenario: Scenario, motion: Motion, times: FloatArray) -> float:
    """Least slack of the motion at ``times`` (inf if there are none)."""
    if not times.size:
        return np.inf
    return float(scenario.slack(*motion.progress(times)[0].T).min())


def _least(holds: Callable[[float], bool], lo: float, hi: float, tolerance: float = DELAY_TOLERANCE) -> float:
    """Bisect to the least value in ``(lo, hi]`` where ``holds`` (true at ``hi``, false at ``lo``)."""
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if holds(mid) else (mid, hi)
    return hi


def sequential(scenario: Scenario, chart: CoordinationChart, profiles: OwnLaws, first: int) -> Motion | None:
    """Robot ``first`` completes its motion, then the other starts (if even that is collision-free)."""
    lead, follow = profiles.laws[first], profiles.laws[1 - first]
    return _if_clear(scenario, _ordered(first, lead, follow.delayed(lead.end)))


def shared_zones(chart: CoordinationChart) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """Each arm's interlock zone: the ``s`` range of its path in which it can meet the other arm.

    The projections of the chart obstacles onto each axis, widened by one
    column in ``s1``; ``None`` when the chart is free.
    """
    occupied = [k for k, iv in enumerate(chart.intervals) if len(iv)]
    if not occupied:
        return None
    s1 = chart.s1
    zone1 = (float(s1[max(occupied[0] - 1, 0)]), float(s1[min(occupied[-1] + 1, len(s1) - 1)]))
    ends = np.concatenate([chart.intervals[k] for k in occupied])
    zone2 = (max(float(ends[:, 0].min()) - 1e-6, 0.0), min(float(ends[:, 1].max()) + 1e-6, 1.0))
    return zone1, zone2


def interlock(scenario: Scenario, chart: CoordinationChart, profiles: ArmProfiles, first: int) -> Motion | None:
    """Industrial interlock: the other arm waits at the edge of its zone until ``first`` has left its own."""
    zones = shared_zones(chart)
    if zones is None:
        return None
    lead = profiles.laws[first]
    exit_time = lead.time_at(zones[first][1])
    held = held_law(scenario, 1 - first, profiles.laws[1 - first], zones[1 - first][0], exit_time)
    return _if_clear(scenario, _ordered(first, lead, held))


def held_law(
    scenario: Scenario,
    arm: int,
    own: ArmLaw,
    entry: float,
    until: float,
    pieces: dict[float, tuple[TimeLaw, TimeLaw]] | None = None,
) -> ArmLaw:
    """Arm ``arm``'s own law ``own`` (from t = 0) if it reaches ``entry`` no sooner than ``until`` (s); else its
    law to ``entry``, a rest there until ``until``, and its law on from there (its own law started at ``until``
    if ``entry`` is its start). ``pieces`` keeps the laws to and from each ``entry`` for the next call."""
    if own.time_at(entry) >= until:
        return own
    if entry <= 0.0:
        return own.delayed(until)
    pieces = {} if pieces is None else pieces
    if entry not in pieces:
        pieces[entry] = (
            arm_law(scenario, arm, (0.0, entry), INTERLOCK_CONVERGENCE),
            arm_law(scenario, arm, (entry, 1.0), INTERLOCK_CONVERGENCE),
        )
    approach, leave = pieces[entry]
    return approach.then(TimeLaw.hold(entry, approach.end, max(until, approach.end))).then(leave)


def synchronized(scenario: Scenario, chart: CoordinationChart, profiles: ArmProfiles) -> Motion | None:
    """Both arms on one common time law along the chart's diagonal, if that is collision-free."""
    diagonal = np.linspace(0.0, 1.0, 401)
    if scenario.slack(diagonal, diagonal).min() < planning_standoff(scenario):
        return None
    return time_curve(scenario, MonotoneCurve(np.array([[0.0, 0.0], [1.0, 1.0]])))


def _if_clear(scenario: Scenario, motion: Motion) -> Motion | None:
    """The motion if its slack says it is collision-free, else ``None``."""
    return motion if least_slack(scenario, motion) >= planning_standoff(scenario) else None


#: Every baseline, name to rule ``(scenario, chart, profiles) -> Motion | None``.
BASELINES: dict[str, Callable[[Scenario, CoordinationChart, ArmProfiles], Motion | None]] = {
    "min_delay_robot1_first": partial(min_delay, first=0),
    "min_delay_robot2_first": partial(min_delay, first=1),
    "sequential_robot1_first": partial(sequential, first=0),
    "sequential_robot2_first": partial(sequential, first=1),
    "interlock_robot1_first": partial(interlock, first=0),
    "interlock_robot2_first": partial(interlock, first=1),
    "synchronized": synchronized,
}
