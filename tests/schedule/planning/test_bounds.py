"""The chart lower bound: its min-max path against brute force, its certified connections, its tightness."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from coordchart.chart.coordination import CoordinationChart
from coordchart.schedule.best_known import BEST_KNOWN
from coordchart.schedule.planning.chart_bound import (
    ROUNDING_SHARE,
    _chain_bound,
    _connections,
    _costs,
    _gaps,
    _min_max_path,
)
from coordchart.schedule.timing.law_bounds import TimeBound
from hypothesis import given, settings
from hypothesis import strategies as st
from support.cells import FEASIBLE, chart_of, scenario, solved

#: Columns and intervals of the random charts checked against brute force.
MAX_COLUMNS = 5


@st.composite
def small_charts(draw):
    """Columns with up to two intervals each, random certified pairs between neighbours, random time bounds."""
    count = draw(st.integers(2, MAX_COLUMNS))
    intervals = []
    for _ in range(count):
        ends = sorted(draw(st.lists(st.floats(0.05, 0.95), min_size=0, max_size=4, unique=True)))
        intervals.append(np.array(ends[: len(ends) // 2 * 2], dtype=float).reshape(-1, 2))
    columns = CoordinationChart(np.linspace(0.0, 1.0, count), tuple(intervals))
    joined = []
    for before, after in itertools.pairwise(intervals):
        pairs = [(a, b) for a in range(len(before)) for b in range(len(after)) if draw(st.booleans())]
        joined.append(np.array(pairs, dtype=np.intp).reshape(-1, 2))
    grid = np.linspace(0.0, 1.0, 9)
    steps = st.lists(st.floats(0.01, 1.0), min_size=8, max_size=8)
    bounds = tuple(TimeBound(grid, np.concatenate([[0.0], np.cumsum(draw(steps))])) for _ in range(2))
    return columns, joined, bounds


def _brute_force(columns: CoordinationChart, joined: list[np.ndarray], bounds: tuple[TimeBound, TimeBound]) -> float:
    """Every sequence of one gap per column, the rules checked one by one: the least largest cost."""
    gaps = [_gaps(column) for column in columns.intervals]
    costs = _costs(columns, bounds)
    best = np.inf
    for sequence in itertools.product(*(range(len(cost)) for cost in costs)):
        if sequence[0] != 0 or sequence[-1] != len(costs[-1]) - 1:
            continue  # the curve starts at s2 = 0 and ends at s2 = 1
        allowed = True
        for k, (g, h) in enumerate(itertools.pairwise(sequence)):
            rises = gaps[k + 1][1][h] >= gaps[k][0][g]
            jumps = any(g <= a and h > b for a, b in joined[k])
            allowed &= rises and not jumps
        if allowed:
            best = min(best, max(cost[g] for cost, g in zip(costs, sequence, strict=True)))
    return best


@given(small_charts())
def test_min_max_path_agrees_with_brute_force_over_gap_sequences(chart):
    columns, joined, bounds = chart
    assert _min_max_path(columns, joined, bounds) == pytest.approx(_brute_force(columns, joined, bounds))


@st.composite
def overlapping_charts(draw):
    """:func:`small_charts` whose certified pairs overlap, as :func:`_connections` certifies only overlaps."""
    columns, joined, bounds = draw(small_charts())
    kept = []
    for k, pairs in enumerate(joined):
        before, after = columns.intervals[k], columns.intervals[k + 1]
        overlap = [(a, b) for a, b in pairs if before[a][0] < after[b][1] and after[b][0] < before[a][1]]
        kept.append(np.array(overlap, dtype=np.intp).reshape(-1, 2))
    return columns, kept, bounds


def _events_order_brute_force(columns: CoordinationChart, joined: list, bounds: tuple[TimeBound, TimeBound]) -> float:
    """Every gap sequence the rules allow, each priced by Bellman-Ford on the explicit event graph: the least."""
    gaps = [_gaps(column) for column in columns.intervals]
    counts = [len(column) for column in columns.intervals]
    first, second = bounds
    sizes = (len(first.grid), len(second.grid))
    best = np.inf
    for sequence in itertools.product(*(range(count + 1) for count in counts)):
        if sequence[0] != 0 or sequence[-1] != counts[-1]:
            continue
        if not all(
            gaps[k + 1][1][h] >= gaps[k][0][g] and not any(g <= a and h > b for a, b in joined[k])
            for k, (g, h) in enumerate(itertools.pairwise(sequence))
        ):
            continue
        # Nodes: robot 1's grid points, then robot 2's; edges (from, to, weight).
        edges = [(k, k + 1, first.elapsed[k + 1] - first.elapsed[k]) for k in range(sizes[0] - 1)]
        edges += [
            (sizes[0] + k, sizes[0] + k + 1, second.elapsed[k + 1] - second.elapsed[k]) for k in range(sizes[1] - 1)
        ]
        for column, (c, gap) in enumerate(zip(columns.s1, sequence, strict=True)):
            for i, (lo, hi) in enumerate(columns.intervals[column]):
                if i >= gap:  # over the curve: robot 1 at c before robot 2 at lo
                    source = max(k for k in range(sizes[0]) if first.grid[k] <= c)
                    target = min(k for k in range(sizes[1]) if second.grid[k] >= lo)
                    edges.append((source, sizes[0] + target, 0.0))
                else:  # under it: robot 2 at hi before robot 1 at c
                    source = max(k for k in range(sizes[1]) if second.grid[k] <= hi)
                    target = min(k for k in range(sizes[0]) if first.grid[k] >= c)
                    edges.append((sizes[0] + source, target, 0.0))
        times = np.zeros(sum(sizes))
        for _ in range(len(times) + 1):
            changed = False
            for a, b, w in edges:
                if times[a] + w > times[b] + 1e-12:
                    times[b], changed = times[a] + w, True
            if not changed:
                best = min(best, max(times[sizes[0] - 1], times[-1]))
                break
    return best


@settings(max_examples=200)
@given(overlapping_charts())
def test_chain_bound_agrees_with_brute_force_over_gap_sequences(chart):
    """The chain bound's enumeration of component sides finds every gap sequence the rules allow, and its
    max-plus scans give what Bellman-Ford gives on the explicit graph of events."""
    columns, joined, bounds = chart
    expected = _events_order_brute_force(columns, joined, bounds)
    found = _chain_bound(columns, joined, bounds)
    if not any(len(column) for column in columns.intervals) or not np.isfinite(expected):
        assert found == -np.inf
    else:
        assert found == pytest.approx(expected * (1.0 - ROUNDING_SHARE), rel=1e-12)


@pytest.mark.parametrize("name", FEASIBLE)
def test_the_bound_is_below_every_verified_schedule_and_within_half_a_percent_of_the_chosen_one(name):
    """The chart bound (chains of events priced) lies under every candidate the pool verified and under
    the best known schedule, and within 0.5 % of the chosen one on every bundled cell."""
    result = solved(name)
    assert all(result.chart_lower_bound <= c.planned_duration for c in result.candidates)
    assert result.chart_lower_bound <= BEST_KNOWN[name][0]
    assert result.best.planned_duration <= 1.005 * result.chart_lower_bound


def test_only_segments_inside_the_obstacle_join_neighbouring_columns():
    """Every certified pair's segment collides at 200 points; some pairs are certified at all."""
    sc, chart = scenario("swap_b"), chart_of("swap_b")
    columns = chart
    connections = _connections(sc, columns)
    assert sum(len(pairs) for pairs in connections) > 0
    for k, pairs in enumerate(connections):
        for a, b in pairs:
            first, second = columns.intervals[k][a], columns.intervals[k + 1][b]
            level = 0.5 * (max(first[0], second[0]) + min(first[1], second[1]))
            s1 = np.linspace(chart.s1[k], chart.s1[k + 1], 200)
            assert (sc.slack(s1, np.full_like(s1, level)) < 0.0).all()


@pytest.mark.parametrize("name", [name for name in FEASIBLE if name != "corridor"])
def test_minimum_delay_is_within_a_tenth_of_a_percent_of_optimal_on_swap_and_transit_cells(name):
    """The chart bound is within 0.1 % of minimum delay's planned duration there, so no schedule can beat
    minimum delay by more (measured: 0.05-0.08 %): the NLP has no room. The best known schedules are above
    ours (swap_b's by 0.2 %: their laws carry TOPPRA's slow entry into path joints), and above the bound."""
    result = solved(name)
    delay = min(c.planned_duration for c in result.candidates if c.name.startswith("min_delay"))
    assert result.chart_lower_bound <= delay <= 1.001 * result.chart_lower_bound
    assert result.chart_lower_bound <= BEST_KNOWN[name][0]
