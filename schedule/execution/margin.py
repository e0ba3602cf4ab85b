"""The timing margin: how late or early each arm may run, independently and at every moment, and stay clear.

Half the least time gap, over the chart obstacles' points, between the plan
times at which the two arms are at that point's positions (derived in
:func:`timing_margin`): read from the chart's interval ends, then found on
the exact geometry by shifting one arm by constant lags.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...chart.coordination import CoordinationChart
from ...chart.scenario import Scenario
from ...chart.types import BoolArray, FloatArray
from ..model.motion import Motion
from ..planning.baselines import shared_zones

#: Plan time step of the tables of ``s_i(t)`` from which arrival times are read, s.
TABLE_STEP = 1e-4
#: Time step of the exact lag scan and of the dense check of a bracketed lag, s.
LAG_CHECK_STEP = 2e-4
#: Lags tried per side before bisection (a colliding lag interval narrower than span / LAG_SAMPLES could be missed;
#: the chart estimate bounds the search, and the tests cross-check both).
LAG_SAMPLES = 40
#: A lag is bisected to this width, s.
LAG_TOLERANCE = 1e-7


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


def lag_slack(
    scenario: Scenario,
    motion: Motion,
    lag: float,
    step: float = LAG_CHECK_STEP,
    window: tuple[float, float] | None = None,
) -> float:
    """Least slack (link gap minus clearance) when robot 2 runs ``lag`` seconds behind its plan.

    Robot 1 follows ``s1(t)``, robot 2 ``s2(t - lag)``; both rest at their ends
    outside the plan's time range. Exact geometry (:meth:`Scenario.slack`),
    sampled every ``step`` seconds over ``window`` (default: the whole motion).
    """
    start, end = window if window is not None else (min(0.0, lag), motion.duration + max(0.0, lag))
    if end < start:
        return np.inf
    return float(_lagged_slack(scenario, motion, lag, _lag_times(start, end, step)).min())


def _lag_times(start: float, end: float, step: float) -> FloatArray:
    """The times of a lag check over ``[start, end]``, about ``step`` apart, s."""
    return np.linspace(start, end, max(int(np.ceil((end - start) / step)), 1) + 1)


def _lagged_slack(scenario: Scenario, motion: Motion, lag: float | FloatArray, t: FloatArray) -> FloatArray:
    """Slack at times ``t`` with robot 2 ``lag`` seconds (one, or one per time) behind its plan, length unit."""
    return scenario.slack(motion.progress(t)[0][:, 0], motion.progress(t - lag)[0][:, 1])


@dataclass(frozen=True)
class _LagCheck:
    """Exact lag checks restricted to the times both arms are inside their shared zones (only there can they meet).

    The plan's own slack is tabulated once, over the times both arms can be
    in their zones with a lag up to ``reach``. Running robot 2 ``lag`` late
    moves its links by at most its link speed times ``|lag|``, and between
    table times both arms' links move no faster than their speeds, so a time
    whose table slack exceeds those bounds is clear for the lag: only the
    others (and any time outside the tabulated range) are evaluated on the
    exact geometry, with the same outcome as evaluating all.
    """

    scenario: Scenario
    motion: Motion
    window1: tuple[float, float]
    window2: tuple[float, float]
    table_t: FloatArray
    table_slack: FloatArray
    speeds: tuple[float, float]

    @classmethod
    def of(
        cls, scenario: Scenario, chart: CoordinationChart, motion: Motion, table: PlanTable, reach: float = np.inf
    ) -> _LagCheck:
        zones = shared_zones(chart)
        if zones is None:
            raise ValueError("a free chart has no shared zones to check")
        zone1, zone2 = zones
        windows = [
            (float(table.first(i, np.array([lo]))[0]), float(table.last(i, np.array([hi]))[0]))
            for i, (lo, hi) in enumerate((zone1, zone2))
        ]
        table_t = _lag_times(0.0, motion.duration, LAG_CHECK_STEP / 4)
        # The times any check within the reach can read, a table step wider; elsewhere everything is doubtful.
        margin = reach + 2.0 * LAG_CHECK_STEP + table_t[1]
        read = (table_t >= max(windows[0][0], windows[1][0]) - margin) & (
            table_t <= min(windows[0][1], windows[1][1]) + margin
        )
        plan_slack = np.full(table_t.shape, -np.inf)
        plan_slack[read] = _lagged_slack(scenario, motion, 0.0, table_t[read])
        speeds = (scenario.arms[0].link_speed_limit, scenario.arms[1].link_speed_limit)
        return cls(scenario, motion, windows[0], windows[1], table_t, plan_slack, speeds)

    def window(self, lag: float, step: float) -> tuple[float, float]:
        """The times a lag check covers: where both arms can be in their zones, a step wider each side, s."""
        start = max(self.window1[0], self.window2[0] + lag, min(0.0, lag) - step) - step
        end = min(self.window1[1], self.window2[1] + lag, self.motion.duration + max(0.0, lag) + step) + step
        return start, end

    def collides(self, lag: float, step: float = LAG_CHECK_STEP) -> bool:
        """Whether the plan with robot 2 ``lag`` s late collides at the check times of its :meth:`window`."""
        return bool(self.collisions(np.array([lag]), step)[0])

    def collisions(self, lags: FloatArray, step: float = LAG_CHECK_STEP) -> BoolArray:
        """:meth:`collides` for each of ``lags`` (shape (m,)), their doubtful times evaluated at once, shape (m,)."""
        times, owners = [np.empty(0)], [np.empty(0, dtype=int)]
        for index, lag in enumerate(lags):
            doubtful = self._doubtful_times(float(lag), step)
            times.append(doubtful)
            owners.append(np.full(doubtful.shape, index))
        t, owner = np.concatenate(times), np.concatenate(owners)
        colliding = np.zeros(len(lags), dtype=bool)
        if t.size:
            colliding[owner[_lagged_slack(self.scenario, self.motion, lags[owner], t) < 0.0]] = True
        return colliding

    def _doubtful_times(self, lag: float, step: float) -> FloatArray:
        """The check times of a lag's :meth:`window` that its table slack does not prove clear, s."""
        start, end = self.window(lag, step)
        if end < start:
            return np.empty(0)
        t = _lag_times(start, end, step)
        # Before the start and after the end both arms rest, so the plan's slack there is its slack at the ends.
        inside = np.clip(t, 0.0, self.motion.duration)
        k = np.clip(np.rint(inside / (self.table_t[1] - self.table_t[0])).astype(int), 0, len(self.table_t) - 1)
        drift = (self.speeds[0] + self.speeds[1]) * np.abs(inside - self.table_t[k]) + self.speeds[1] * abs(lag)
        # A percent on the bound, and the contact tolerance as a rounding floor, keep the proof on the safe side.
        return t[self.table_slack[k] <= 1.01 * drift + self.scenario.contact_tolerance]

    def first_colliding(self, sign: float, span: float) -> float:
        """The least ``|lag|`` of the given sign within ``span`` at which the lagged plan collides, from below.

        Returns the largest lag checked clear under it (``inf``: no collision within ``span``).
        """
        sizes = np.linspace(0.0, span, LAG_SAMPLES + 1)
        colliding = np.flatnonzero(self.collisions(sign * sizes[1:]))
        if not colliding.size:
            return np.inf
        lo, hi = float(sizes[colliding[0]]), float(sizes[colliding[0] + 1])
        # Relative as well as absolute: a plan that touches its clearance has a margin far below 1e-7 s.
        while hi - lo > min(LAG_TOLERANCE, 0.01 * hi):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if self.collides(sign * mid, LAG_CHECK_STEP / 4) else (mid, hi)
        # The largest lag proven clear, so the margin is never overstated.
        return lo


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
    span = 4.0 * estimate + 4.0 * TABLE_STEP
    check = _LagCheck.of(scenario, chart, motion, table, reach=span)
    exact = 0.5 * min(check.first_colliding(sign, span) for sign in (1.0, -1.0))
    return exact if np.isfinite(exact) else estimate
