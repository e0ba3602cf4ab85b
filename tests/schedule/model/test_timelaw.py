"""Time laws of piecewise-constant acceleration (schedule.model.timelaw)."""

from __future__ import annotations

import numpy as np
import pytest
from coordchart.schedule.model.timelaw import TimeLaw
from hypothesis import given, settings
from hypothesis import strategies as st


@settings(max_examples=80, deadline=None)
@given(st.lists(st.floats(0.01, 5.0), min_size=3, max_size=12), st.floats(0.1, 10.0))
def test_time_law_is_continuous_and_consistent(rates, span):
    grid = np.linspace(0.0, span, len(rates) + 2)
    law = TimeLaw.from_grid(grid, np.array([0.0, *rates, 0.0]))
    times = np.linspace(law.start, law.end, 2001)
    x, v, _ = law.evaluate(times)
    assert x[0] == 0.0 and x[-1] == span and v[0] == 0.0 and v[-1] == 0.0
    assert np.all(np.diff(x) >= -1e-12)
    x_knots, v_knots, _ = law.evaluate(law.t)
    assert np.allclose(x_knots, grid) and np.allclose(v_knots, [0.0, *rates, 0.0])
    mid = 0.5 * (law.t[:-1] + law.t[1:])
    # Constant acceleration: the mid-time position is the knot average plus the known correction.
    x_mid = law.evaluate(mid)[0]
    dt = np.diff(law.t)
    expected = grid[:-1] + law.v[:-1] * dt / 2 + (law.v[1:] - law.v[:-1]) / dt * dt**2 / 8
    assert np.allclose(x_mid, expected)
    for level in np.linspace(0.0, span, 7):
        assert law.evaluate(np.array([law.time_at(level)]))[0][0] == pytest.approx(level, abs=1e-9 * span + 1e-12)


@settings(max_examples=80, deadline=None)
@given(
    st.lists(st.floats(0.0, 5.0), min_size=3, max_size=12),
    st.lists(st.floats(-0.2, 1.2), min_size=1, max_size=40),
)
def test_the_first_times_of_many_levels_are_each_first_time(rates, levels):
    """``times_at`` against an independent reading of the law: where ``x`` is first at or above each level on a
    dense clock, within one clock step (and at the level's own time the law is at it)."""
    rates = [max(r, 0.05) for r in rates]  # the law may not stall between grid points
    law = TimeLaw.from_grid(np.linspace(0.0, 1.0, len(rates) + 2), np.array([0.0, *rates, 0.0]))
    clock = np.linspace(law.start, law.end, 20001)
    x = law.evaluate(clock)[0]
    levels = np.array(levels)
    found = law.times_at(levels)
    first = clock[np.minimum(np.searchsorted(x, np.clip(levels, 0.0, 1.0), side="left"), len(clock) - 1)]
    step = clock[1] - clock[0]
    assert np.all(np.abs(found - first) <= step + 1e-12)
    inside = (levels > 0.0) & (levels < 1.0)
    assert np.allclose(law.evaluate(found[inside])[0], levels[inside], atol=1e-9)
