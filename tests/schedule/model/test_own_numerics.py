"""The small numerics the planner does itself, against scipy's (which only the tests load)."""

from __future__ import annotations

import numpy as np
from coordchart.schedule.model.curves import Pchip
from coordchart.schedule.planning.search import label_regions
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage
from scipy.interpolate import PchipInterpolator


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.1, 0.7))
def test_regions_are_scipys_four_connected_labels(seed, density):
    mask = np.random.default_rng(seed).random((40, 55)) < density
    ours = label_regions(mask)
    theirs, count = ndimage.label(mask)
    assert ours.max() == count and np.all((ours > 0) == mask)
    assert len(set(zip(ours[mask].tolist(), theirs[mask].tolist(), strict=True))) == count  # the same partition


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.01, 1.0), min_size=2, max_size=15), st.lists(st.floats(0.0, 1.0), min_size=15, max_size=15))
def test_pchip_is_scipys_and_monotone(steps, rises):
    x = np.concatenate([[0.0], np.cumsum(steps)])
    y = np.concatenate([[0.0], np.cumsum(np.array(rises[: len(steps)]) * (np.array(rises[: len(steps)]) > 0.3))])
    at = np.linspace(x[0], x[-1], 400)
    ours = Pchip(x, y)
    for order in range(3):
        assert np.allclose(ours(at, order), PchipInterpolator(x, y)(at, order), rtol=1e-9, atol=1e-9)
    assert np.all(np.diff(ours(at)) >= -1e-12)
