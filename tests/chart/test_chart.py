"""The coordination chart against independent geometry, its symmetry, and monotone connectivity."""

from __future__ import annotations

import json

import numpy as np
import pytest
from coordchart.chart import build_chart, bundled_scenario_path, bundled_scenarios, monotone_reachable
from coordchart.schedule.checking.verify import link_surface_distance
from coordchart.schedule.cli.main import main
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from support.cells import chart_of, scenario


def independent_intervals(sc, s1: float, samples: int = 4001) -> np.ndarray:
    """Dense sampling plus bisection of the closest-point link gap (not the chart's distance code)."""
    q1 = sc.robots[0].positions([s1])[0]

    def gap(s2: np.ndarray) -> np.ndarray:
        q2 = sc.robots[1].positions(s2)
        q = np.column_stack([np.broadcast_to(q1, q2.shape), q2])
        return link_surface_distance(sc, q) - sc.clearance

    s2 = np.linspace(0.0, 1.0, samples)
    g = gap(s2)
    edges = [0.0] if g[0] < 0 else []
    for k in np.flatnonzero((g[:-1] < 0) != (g[1:] < 0)):
        lo, hi = s2[k], s2[k + 1]
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if (gap(np.array([mid]))[0] < 0) == (g[k] < 0) else (lo, mid)
        edges.append(0.5 * (lo + hi))
    if len(edges) % 2:
        edges.append(1.0)
    return np.asarray(edges).reshape(-1, 2)


@pytest.mark.slow
@pytest.mark.parametrize("name", bundled_scenarios())
def test_chart_json_agrees_with_independent_geometry(tmp_path, name):
    assert main(["chart", str(bundled_scenario_path(name)), "--out", str(tmp_path), "--no-figures"]) == 0
    document = json.loads((tmp_path / "chart.json").read_text())
    assert len(document["s1"]) == len(document["intervals"]) == 401
    sc = scenario(name)
    for k in range(0, 401, 16):
        ours = np.asarray(document["intervals"][k]).reshape(-1, 2)
        theirs = independent_intervals(sc, document["s1"][k])
        assert ours.shape == theirs.shape, f"column {k}: {ours} vs {theirs}"
        assert np.abs(ours - theirs).max(initial=0.0) < 1e-6


@pytest.mark.slow
def test_intervals_are_sorted_and_disjoint():
    for name in bundled_scenarios():
        for column in chart_of(name).intervals:
            flat = column.ravel()
            assert np.all(np.diff(flat) >= 0.0)


def test_a_thin_interval_between_samples_is_found():
    """Certification: coarse initial samples must not hide collisions (compare 9 vs 513 samples)."""
    sc = scenario("swap_b")
    coarse, fine = build_chart(sc, columns=41, samples=9), build_chart(sc, columns=41, samples=513)
    for a, b in zip(coarse.intervals, fine.intervals, strict=True):
        assert a.shape == b.shape and np.abs(a - b).max(initial=0.0) < 1e-8


@pytest.mark.parametrize("name", ["transit_a", "swap_a", "corridor"])
def test_swapping_the_robots_transposes_the_chart(name):
    forward = chart_of(name)
    swapped = build_chart(scenario(name).swapped())
    grid = forward.s1
    mismatches = 0
    for k in range(0, 401, 8):
        a = forward.blocked(k, grid)
        b = np.array([swapped.blocked(j, grid[k]) for j in range(401)])
        near = np.array([min(np.abs(forward.intervals[k] - g).min(initial=1.0), 1.0) < 1e-5 for g in grid])
        mismatches += int(np.count_nonzero((a != b) & ~near))
    assert mismatches == 0


def test_deadlock_is_blocked_and_explained():
    connectivity = chart_of("deadlock").connectivity()
    assert connectivity.blocked and not connectivity.connected
    assert "goal (1, 1) is enclosed" in connectivity.message


@pytest.mark.parametrize("name", [n for n in bundled_scenarios() if n != "deadlock"])
def test_feasible_scenarios_are_connected(name):
    assert chart_of(name).connectivity().connected


@settings(max_examples=60, deadline=None)
@given(arrays(bool, st.tuples(st.integers(2, 12), st.integers(2, 12)), elements=st.booleans()))
def test_reachable_cells_are_free_and_have_a_monotone_predecessor(free):
    reach = monotone_reachable(free)
    assert not np.any(reach & ~free)
    for i, j in zip(*np.nonzero(reach), strict=True):
        if (i, j) != (0, 0):
            assert (i > 0 and reach[i - 1, j]) or (j > 0 and reach[i, j - 1])


@settings(max_examples=60, deadline=None)
@given(arrays(bool, st.tuples(st.integers(2, 10), st.integers(2, 10)), elements=st.booleans()))
def test_reachability_agrees_with_brute_force(free):
    n1, n2 = free.shape
    expected = np.zeros_like(free)
    for i in range(n1):
        for j in range(n2):
            if free[i, j]:
                expected[i, j] = (i, j) == (0, 0) or (i > 0 and expected[i - 1, j]) or (j > 0 and expected[i, j - 1])
    assert np.array_equal(monotone_reachable(free), expected)


def test_signed_distance_is_negative_inside_and_positive_outside():
    chart = chart_of("transit_a")
    rows = np.linspace(0, 1, 101)
    _, distance = chart.signed_distance(rows, column_step=4)
    for k, column in enumerate(range(0, 401, 4)):
        blocked = chart.blocked(column, rows)
        assert np.all(distance[k][blocked] <= 0.0) and np.all(distance[k][~blocked] >= 0.0)
    assert distance.min() < -0.05 and distance.max() > 0.05


@settings(max_examples=25, deadline=None)
@given(cells1=st.integers(3, 450), cells2=st.integers(3, 300))
def test_occupancy_at_any_resolution_brackets_the_chart(cells1, cells2):
    chart = chart_of("swap_b")
    conservative = chart.occupancy(cells2, conservative=True, cells1=cells1)
    optimistic = chart.occupancy(cells2, conservative=False, cells1=cells1)
    assert conservative.shape == optimistic.shape == (cells1, cells2)
    assert not np.any(optimistic & ~conservative)
    # Each column's own blocked points fall in conservative cells.
    s2 = np.linspace(0.0, 1.0, 257)
    for k in range(0, chart.columns, 40):
        i = min(int(chart.s1[k] * cells1), cells1 - 1)
        j = np.minimum((s2 * cells2).astype(int), cells2 - 1)
        assert np.all(conservative[i, j[chart.blocked(k, s2)]])


@pytest.mark.parametrize("name", ["transit_a", "corridor", "deadlock"])
def test_outlines_are_closed_and_run_through_interval_ends(name):
    chart = chart_of(name)
    outlines = chart.outlines()
    assert outlines
    ends = {
        (round(float(s1), 12), round(float(v), 12))
        for s1, iv in zip(chart.s1, chart.intervals, strict=True)
        for v in iv.ravel()
    }
    for outline in outlines:
        assert np.allclose(outline[0], outline[-1])
        assert {(round(float(a), 12), round(float(b), 12)) for a, b in outline} <= ends
    assert sum(len(o) - 1 for o in outlines) == sum(2 * len(iv) for iv in chart.intervals)


@pytest.mark.parametrize("name", ["transit_a", "swap_c", "corridor", "deadlock"])
def test_drawn_regions_cover_every_interval_and_no_free_column_point(name):
    """The few polygons drawn for the obstacles hold every certified interval (sampled inside each) and no point
    that is free in its own column and in both neighbouring columns."""
    from matplotlib.path import Path

    chart = chart_of(name)
    regions = [Path(region) for region in chart.regions()]
    assert 0 < len(regions) == len(chart.outlines())

    def covered(points: np.ndarray) -> np.ndarray:
        return np.any([region.contains_points(points, radius=1e-9) for region in regions], axis=0)

    s2 = np.linspace(0.0, 1.0, 401)
    for k in range(0, chart.columns, 7):
        inside = np.concatenate([np.linspace(lo, hi, 9)[1:-1] for lo, hi in chart.intervals[k]] or [np.zeros(0)])
        assert covered(np.column_stack([np.full(inside.shape, chart.s1[k]), inside])).all()
        if 0 < k < chart.columns - 1:
            free = ~np.any([chart.blocked(j, s2) for j in (k - 1, k, k + 1)], axis=0)
            assert not covered(np.column_stack([np.full(s2.shape, chart.s1[k]), s2])[free]).any()
