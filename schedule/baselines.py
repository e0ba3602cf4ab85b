"""Baseline coordinations: what practice does without a coordination chart.

Each function returns a complete :class:`~schedule.motion.Motion` or ``None``
when the rule gives no collision-free schedule here. All are verified later
like any other candidate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from chart.coordination import CoordinationChart
from chart.scenario import Scenario
from schedule.motion import IndependentMotion, MonotoneCurve, Motion, arm_law, time_curve
from schedule.timelaw import TimeLaw

FloatArray = NDArray[np.float64]

#: Least link gap (length unit) kept by planned schedules beyond the clearance, against sampling between checks.
PLAN_MARGIN = 1e-3
#: Time samples per second used to check a planned motion against the chart's margin.
CHECK_RATE = 1000.0
#: Delays tried before bisecting to the least safe one.
DELAY_STEPS = 48


@dataclass(frozen=True)
class ArmProfiles:
    """Each arm's own time-optimal law from s = 0 to 1 (resting at its sharp corners).

    Parameters
    ----------
    laws : tuple of TimeLaw
        At 99.8 % of the limits, as every exported schedule.
    optimal : tuple of TimeLaw
        At the full limits: ``T1*`` and ``T2*``, and the bounds built on them.
    """

    laws: tuple[TimeLaw, TimeLaw]
    optimal: tuple[TimeLaw, TimeLaw]

    @property
    def bounds(self) -> tuple[float, float]:
        """``(T1*, T2*)``, s."""
        return self.optimal[0].duration, self.optimal[1].duration

    @property
    def lower_bound(self) -> float:
        """``max(T1*, T2*)``, s."""
        return max(self.bounds)


def arm_profiles(scenario: Scenario) -> ArmProfiles:
    """Per-arm time-optimal profiles and the lower bound."""
    laws = (arm_law(scenario, 0), arm_law(scenario, 1))
    return ArmProfiles(laws, (arm_law(scenario, 0, limit_share=1.0), arm_law(scenario, 1, limit_share=1.0)))


def least_margin(scenario: Scenario, motion: Motion) -> float:
    """Least chart margin (link gap minus clearance) over the motion, sampled at :data:`CHECK_RATE`."""
    times = np.linspace(0.0, motion.duration, max(int(motion.duration * CHECK_RATE), 2) + 1)
    s = motion.progress(times)[0]
    return float(scenario.margin(s[:, 0], s[:, 1]).min())


def _ordered(first: int, lead: TimeLaw, follow: TimeLaw) -> IndependentMotion:
    return IndependentMotion((lead, follow) if first == 0 else (follow, lead))


def min_delay(scenario: Scenario, chart: CoordinationChart, profiles: ArmProfiles, first: int) -> Motion | None:
    """Robot ``first`` runs its own optimal motion; the other the same, the least safe delay later.

    Delays on a grid are screened on the chart (fast, conservative between
    columns); around the first one it passes, the grid step is settled and
    bisected on the exact geometry.
    """
    lead, follow = profiles.laws[first], profiles.laws[1 - first]

    def motion(delay: float) -> IndependentMotion:
        return _ordered(first, lead, follow.delayed(delay))

    def clear_on_chart(delay: float) -> bool:
        moving = motion(delay)
        times = np.linspace(0.0, moving.duration, max(int(moving.duration * CHECK_RATE), 2) + 1)
        s = moving.progress(times)[0]
        return not chart.collides(s[:, 0], s[:, 1]).any()

    def clear(delay: float) -> bool:
        return least_margin(scenario, motion(delay)) >= PLAN_MARGIN

    delays = np.linspace(0.0, lead.end, DELAY_STEPS + 1)
    k = next((k for k, d in enumerate(delays) if clear_on_chart(float(d))), None)
    if k is None:
        return None
    # The chart screen is conservative between its columns: settle the grid step on the exact geometry.
    while k < DELAY_STEPS and not clear(float(delays[k])):
        k += 1
    while k > 0 and clear(float(delays[k - 1])):
        k -= 1
    if not clear(float(delays[k])):
        return None
    return motion(_least(clear, float(delays[k - 1]), float(delays[k])) if k > 0 else 0.0)


def _least(holds, lo: float, hi: float, tolerance: float = 1e-4) -> float:
    """Bisect to the least value in ``(lo, hi]`` where ``holds`` (true at ``hi``, false at ``lo``).

    0.1 ms is finer than any sample step a schedule is exported at.
    """
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if holds(mid) else (mid, hi)
    return hi


def sequential(profiles: ArmProfiles, first: int) -> Motion:
    """Robot ``first`` completes its motion, then the other starts."""
    lead, follow = profiles.laws[first], profiles.laws[1 - first]
    return _ordered(first, lead, follow.delayed(lead.end))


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
    entry = zones[1 - first][0]
    own = profiles.laws[1 - first]
    if own.time_at(entry) >= exit_time:
        return _ordered(first, lead, own)
    if entry <= 0.0:
        return _ordered(first, lead, own.delayed(exit_time))
    approach = arm_law(scenario, 1 - first, (0.0, entry))
    wait = TimeLaw.hold(entry, approach.end, max(exit_time, approach.end))
    return _ordered(first, lead, approach.then(wait).then(arm_law(scenario, 1 - first, (entry, 1.0))))


def synchronized(scenario: Scenario) -> Motion | None:
    """Both arms on one common time law along the chart's diagonal, if that is collision-free."""
    diagonal = np.linspace(0.0, 1.0, 401)
    if scenario.margin(diagonal, diagonal).min() < PLAN_MARGIN:
        return None
    return time_curve(scenario, MonotoneCurve(np.array([[0.0, 0.0], [1.0, 1.0]])))
