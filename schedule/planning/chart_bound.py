"""A lower bound on the duration of any schedule, from the chart obstacles.

The argument. A monotone collision-free schedule of duration ``T`` traces a
curve in the chart. At a column ``s1 = c`` the curve occupies a range
``[g-, g+]`` of ``s2`` (a single point while both arms move, a stretch
while robot 1 waits at ``c``), and that range lies in one free gap of the
column, since no collision interval can be crossed. For an obstacle point
``(c, y)`` above it (``y > g+``), robot 2 first reaches ``y`` only after
robot 1 has passed ``c``, so ``T >= t1(c) + r2(y)``; for one below
(``y < g-``), robot 1 first reaches ``c`` only after robot 2 has passed
``y``, so ``T >= t2(y) + r1(c)``. Here ``t_i(s)`` is a lower bound on the
time arm ``i`` needs to reach ``s`` from rest, and ``r_i(s)`` one on the
time from ``s`` to rest at 1, whatever it did before
(:func:`~coordchart.schedule.timing.law_bounds.law_bound`, which bounds every
feasible law of the arm's path; waiting only adds time). Both are monotone,
so a column's worst points are the interval ends next to the gap.

Every schedule thus picks one gap per column, and lasts at least the
largest of those columns' costs. From one column to the next the curve
moves up or stays, so the next gap's top is not below the previous gap's
bottom; and where an interval of one column and one of the next share a
level ``y`` whose whole segment between the two columns is certified in
collision, the curve cannot pass under the first and over the second. The
certificate samples the segment on the exact geometry: the gap between the
arms changes with ``s1`` no faster than robot 1's fastest link point
(:func:`~coordchart.chart.coordination.link_speed_bound`), so the segment
collides when the largest sample lies deeper than that speed times half the
sample spacing. The bound is the least largest cost over every gap sequence
these rules allow: a min-max path through the columns, found by dynamic
programming.

Each rule only removes sequences no schedule can follow, and a connection
that is not certified is simply not used. Obstacle points are the chart's
certified collision intervals with each end pulled inside by twice
the bisection tolerance and confirmed on the exact geometry
(``Scenario.slack < 0``); an interval whose ends do not confirm is left
out. Leaving points or connections out only lowers the bound.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from ...chart.coordination import END_TOLERANCE, CoordinationChart, link_speed_bound
from ...chart.scenario import Scenario
from ...chart.types import FloatArray
from ..timing.law_bounds import TimeBound

#: Samples along a segment between neighbouring columns to certify it in collision.
SEGMENT_SAMPLES = 9


def chart_lower_bound(scenario: Scenario, chart: CoordinationChart, bounds: tuple[TimeBound, TimeBound]) -> float:
    """Least duration any monotone collision-free schedule can have, s.

    Parameters
    ----------
    scenario : Scenario
        For confirming obstacle points on the exact geometry.
    chart : CoordinationChart
    bounds : tuple of TimeBound
        Each arm's provable time bounds.

    Returns
    -------
    float
        At least the larger of the two arms' own lower bounds.
    """
    floor = max(bounds[0].duration, bounds[1].duration)
    confirmed = _confirmed(scenario, chart)
    return max(floor, _min_max_path(confirmed, _connections(scenario, confirmed), bounds))


def _confirmed(scenario: Scenario, chart: CoordinationChart) -> CoordinationChart:
    """The chart with its intervals pulled in by ``2 END_TOLERANCE`` at both ends, kept where both ends collide."""
    inner = [column + np.array([2.0, -2.0]) * END_TOLERANCE for column in chart.intervals]
    pulled = CoordinationChart(chart.s1, tuple(column[column[:, 1] >= column[:, 0]] for column in inner), chart.name)
    at, ends, splits = _flattened(pulled)
    kept = np.split((scenario.slack(np.column_stack([at, at]), ends) < 0.0).all(axis=1), splits)
    return CoordinationChart(
        chart.s1, tuple(column[keep] for column, keep in zip(pulled.intervals, kept, strict=True)), chart.name
    )


def _flattened(columns: CoordinationChart) -> tuple[FloatArray, FloatArray, NDArray[np.intp]]:
    """Every column's intervals in one array: each one's column ``s1`` (n,), its ends (n, 2), and the
    indices that split them back into columns (``np.split``)."""
    counts = [len(column) for column in columns.intervals]
    ends = np.concatenate([column.reshape(-1, 2) for column in columns.intervals]) if counts else np.empty((0, 2))
    return np.repeat(columns.s1, counts), ends, np.cumsum(counts)[:-1]


def _connections(scenario: Scenario, columns: CoordinationChart) -> list[NDArray[np.intp]]:
    """Per pair of neighbouring columns, the interval pairs ``(a, b)`` joined by a certified colliding segment.

    Intervals ``a`` of column ``k`` and ``b`` of column ``k + 1`` that overlap
    are tried at the middle of their overlap; shape (p_k, 2) per pair.
    """
    pairs, levels, spans = [], [], []
    for k, (lower, upper) in enumerate(itertools.pairwise(columns.intervals)):
        for (a, first), (b, second) in itertools.product(enumerate(lower), enumerate(upper)):
            low, high = max(first[0], second[0]), min(first[1], second[1])
            if low <= high:
                pairs.append((k, a, b))
                levels.append(0.5 * (low + high))
                spans.append(columns.s1[k : k + 2])
    found: list[list[tuple[int, int]]] = [[] for _ in range(max(len(columns.s1) - 1, 0))]
    if not pairs:
        return [np.empty((0, 2), dtype=np.intp) for _ in found]
    fractions = np.linspace(0.0, 1.0, SEGMENT_SAMPLES)
    span = np.asarray(spans)
    s1 = span[:, :1] + np.diff(span, axis=1) * fractions[None, :]
    deepest = scenario.slack(s1, np.repeat(np.asarray(levels)[:, None], SEGMENT_SAMPLES, axis=1)).max(axis=1)
    slack = link_speed_bound(scenario.swapped()) * 0.5 * np.diff(span, axis=1)[:, 0] / (SEGMENT_SAMPLES - 1)
    for (k, a, b), certified in zip(pairs, deepest + slack < 0.0, strict=True):
        if certified:
            found[k].append((a, b))
    return [np.array(joined, dtype=np.intp).reshape(-1, 2) for joined in found]


def _gaps(column: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Bottoms and tops of a column's free gaps, shape (m + 1,) each (gap ``g`` lies under interval ``g``)."""
    return np.concatenate([[0.0], column[:, 1]]), np.concatenate([column[:, 0], [1.0]])


def _costs(columns: CoordinationChart, bounds: tuple[TimeBound, TimeBound]) -> list[FloatArray]:
    """Per column, the least duration of a schedule whose curve passes it in each gap, s, shape (m_k + 1,).

    Intervals above the gap are passed by robot 1 first (``t1(c) + r2(lo)``),
    those below by robot 2 first (``t2(hi) + r1(c)``); the nearest one on each side costs most.
    """
    first, second = bounds
    c, ends, splits = _flattened(columns)
    above = np.split(first.arrival(c) + second.remaining(ends[:, 0]), splits)
    below = np.split(second.arrival(ends[:, 1]) + first.remaining(c), splits)
    return [
        np.maximum(np.append(up, -np.inf), np.insert(down, 0, -np.inf)) for up, down in zip(above, below, strict=True)
    ]


def _moves(before: FloatArray, after: FloatArray, joined: NDArray[np.intp]) -> NDArray[np.bool_]:
    """Which gap ``h`` of a column the curve can reach from gap ``g`` of the one before, shape (m' + 1, m + 1).

    Up or level only, and never from under interval ``a`` to over interval
    ``b`` of a certified pair ``(a, b)``.
    """
    bottoms, tops = _gaps(before)[0], _gaps(after)[1]
    allowed = tops[:, None] >= bottoms[None, :]
    g, h = np.arange(len(bottoms)), np.arange(len(tops))
    for a, b in joined:
        allowed &= ~((h[:, None] > b) & (g[None, :] <= a))
    return allowed


def _min_max_path(
    columns: CoordinationChart, connections: list[NDArray[np.intp]], bounds: tuple[TimeBound, TimeBound]
) -> float:
    """The least, over gap sequences from (0, 0) to (1, 1), of their largest column cost, s.

    ``best[g]`` after column ``k`` is the least largest cost so far over the
    sequences that reach gap ``g`` of column ``k``.
    """
    costs = _costs(columns, bounds)
    best = np.full(len(costs[0]), np.inf)
    # The curve leaves (0, 0) in the gap above s2 = 0 and reaches (1, 1) in the one below s2 = 1.
    best[0] = costs[0][0]
    for k, joined in enumerate(connections):
        allowed = _moves(columns.intervals[k], columns.intervals[k + 1], joined)
        best = np.maximum(np.where(allowed, best[None, :], np.inf).min(axis=1), costs[k + 1])
    return float(best[-1])
