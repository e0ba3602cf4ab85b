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

That bound prices one obstacle point at a time. Chains of events are priced
too (:func:`_chain_bound`). Intervals joined by certified pairs form a
component, and a schedule passes a whole component on one side: over a pair
``(a, b)`` it can neither drop from over ``a`` to under ``b`` (they overlap,
and the curve does not go down) nor rise from under ``a`` to over ``b`` (the
segment between them collides). Given the side of every component, each
column's gap follows, and the gap sequence must obey the rules above. For
such a side assignment every obstacle interval ``(c, [lo, hi])`` orders two
events of any schedule: under the curve, robot 2 reaches ``hi`` no later
than robot 1 first reaches ``c``; over it, robot 1 first reaches ``c`` no
later than robot 2 first reaches ``lo``. With each arm's first arrival times
at its bound grid at least its provable segment times apart, the earliest
times that satisfy all of this are a longest path from rest at 0, computed
as a fixpoint of each arm's max-plus scan; a schedule's own arrival times
satisfy every constraint, so they are at least those. The bound is the
least over the assignments of the later arm's earliest arrival at 1. It
drops the arms' acceleration coupling between events (an arm may stop at
once).

Each rule only removes sequences no schedule can follow, and a connection
that is not certified is simply not used. Obstacle points are the chart's
certified collision intervals with each end pulled inside by twice
the bisection tolerance and confirmed on the exact geometry
(``Scenario.slack < 0``); an interval whose ends do not confirm is left
out. Leaving points or connections out only lowers the bound.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...chart.coordination import END_TOLERANCE, CoordinationChart, link_speed_bound
from ...chart.scenario import Scenario
from ...chart.types import FloatArray
from ..timing.law_bounds import TimeBound

#: Samples along a segment between neighbouring columns to certify it in collision.
SEGMENT_SAMPLES = 9
#: Most obstacle components whose side assignments are all tried (2^12); beyond, chains are not priced.
MAX_COMPONENTS = 12
#: Share taken off the chain bound for the rounding of its scans (far below any gap it measures).
ROUNDING_SHARE = 1e-9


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
    connections = _connections(scenario, confirmed)
    return max(floor, _min_max_path(confirmed, connections, bounds), _chain_bound(confirmed, connections, bounds))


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


def _chain_bound(
    columns: CoordinationChart, connections: list[NDArray[np.intp]], bounds: tuple[TimeBound, TimeBound]
) -> float:
    """The least over realizable side assignments of the earliest finish that orders every obstacle's events, s.

    See the module docstring; ``-inf`` (no bound) when there are no components, more than
    :data:`MAX_COMPONENTS`, or no realizable assignment.
    """
    label = _components(columns, connections)
    if not label.size or label.max() >= MAX_COMPONENTS:
        return -np.inf
    events = _Events.of(columns, bounds)
    moves = [_moves(columns.intervals[k], columns.intervals[k + 1], joined) for k, joined in enumerate(connections)]
    fastest = np.inf
    for bits in range(2 ** (int(label.max()) + 1)):
        over = ((bits >> label) & 1).astype(bool)  # True: the interval lies over the curve
        gaps = _gap_sequence(columns, over)
        if gaps is not None and all(allowed[gaps[k + 1], gaps[k]] for k, allowed in enumerate(moves)):
            fastest = min(fastest, events.earliest_finish(over))
    # No realizable assignment cannot happen once the chart is connected; if it did, nothing would be proven.
    return fastest * (1.0 - ROUNDING_SHARE) if np.isfinite(fastest) else -np.inf


def _components(columns: CoordinationChart, connections: list[NDArray[np.intp]]) -> NDArray[np.intp]:
    """A component label per interval (in :func:`_flattened` order), intervals joined by certified pairs sharing one."""
    offsets = np.concatenate([[0], np.cumsum([len(column) for column in columns.intervals])])
    parent = np.arange(offsets[-1])

    def root(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = int(parent[x])
        return x

    for k, joined in enumerate(connections):
        for a, b in joined:
            parent[root(int(offsets[k] + a))] = root(int(offsets[k + 1] + b))
    roots = np.array([root(x) for x in range(offsets[-1])], dtype=np.intp)
    return np.unique(roots, return_inverse=True)[1].astype(np.intp)


def _gap_sequence(columns: CoordinationChart, over: NDArray[np.bool_]) -> list[int] | None:
    """Each column's gap under sides ``over`` (per interval), or None if a column's sides admit no gap.

    The intervals under the curve must all lie below those over it; the curve starts in the lowest gap
    of the first column and ends in the highest of the last.
    """
    gaps, start = [], 0
    for column in columns.intervals:
        sides = over[start : start + len(column)]
        start += len(column)
        gap = int(np.count_nonzero(~sides))
        if sides[:gap].any() or not sides[gap:].all():
            return None
        gaps.append(gap)
    if gaps[0] != 0 or gaps[-1] != len(columns.intervals[-1]):
        return None
    return gaps


@dataclass(frozen=True)
class _Events:
    """The obstacle intervals' events on each arm's bound grid, for :meth:`earliest_finish`.

    Attributes
    ----------
    elapsed : (ndarray, ndarray)
        Each arm's provable time from rest at 0 to every grid point (:class:`TimeBound`), s.
    column_before, column_after : ndarray of int, shape (n,)
        Robot 1's grid points at or before, and at or after, each interval's column.
    low_after, high_before : ndarray of int, shape (n,)
        Robot 2's grid points at or after each interval's lower end, and at or before its upper end.
    """

    elapsed: tuple[FloatArray, FloatArray]
    column_before: NDArray[np.intp]
    column_after: NDArray[np.intp]
    low_after: NDArray[np.intp]
    high_before: NDArray[np.intp]

    @classmethod
    def of(cls, columns: CoordinationChart, bounds: tuple[TimeBound, TimeBound]) -> _Events:
        c, ends, _ = _flattened(columns)
        first, second = bounds[0].grid, bounds[1].grid
        return cls(
            (bounds[0].elapsed, bounds[1].elapsed),
            _at_or_before(first, c),
            _at_or_after(first, c),
            _at_or_after(second, ends[:, 0]),
            _at_or_before(second, ends[:, 1]),
        )

    def earliest_finish(self, over: NDArray[np.bool_]) -> float:
        """The later arm's earliest first arrival at 1 with every interval's events in the order ``over`` gives, s.

        Moving an event to a grid point keeps its constraint valid: an arrival is no later at an earlier
        point. A cycle of positive length (sides no schedule can take) stops the fixpoint from settling
        within one round per constraint: ``inf``.
        """
        under = ~over
        times = [_scan(np.zeros(len(e)), e) for e in self.elapsed]
        for _ in range(len(over) + 2):
            second = np.zeros(len(times[1]))
            np.maximum.at(second, self.low_after[over], times[0][self.column_before[over]])
            first = np.zeros(len(times[0]))
            np.maximum.at(first, self.column_after[under], times[1][self.high_before[under]])
            settled = [_scan(first, self.elapsed[0]), _scan(second, self.elapsed[1])]
            if all(np.array_equal(new, old) for new, old in zip(settled, times, strict=True)):
                return float(max(times[0][-1], times[1][-1]))
            times = settled
        return np.inf


def _scan(floor: FloatArray, elapsed: FloatArray) -> FloatArray:
    """Earliest times at grid points at least ``floor`` and at least ``elapsed``'s steps apart (a max-plus scan)."""
    return elapsed + np.maximum.accumulate(floor - elapsed)


def _at_or_before(grid: FloatArray, x: FloatArray) -> NDArray[np.intp]:
    """Index of the grid point at or before each ``x``."""
    return np.clip(np.searchsorted(grid, x, side="right") - 1, 0, len(grid) - 1)


def _at_or_after(grid: FloatArray, x: FloatArray) -> NDArray[np.intp]:
    """Index of the grid point at or after each ``x``."""
    return np.clip(np.searchsorted(grid, x, side="left"), 0, len(grid) - 1)
