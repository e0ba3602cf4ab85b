"""A lower bound on the duration of any schedule, from the chart obstacles.

A monotone curve from (0, 0) to (1, 1) splits the chart in two, so every
connected obstacle lies wholly above-left or wholly below-right of it.
Above-left, for each obstacle point ``(a, b)`` robot 2 reaches ``s2 = b``
only after robot 1 has passed ``s1 = a``: ``T >= t1(a) + r2(b)``. Below-right,
``T >= t2(b) + r1(a)``. Here ``t_i(s)`` is the earliest time arm ``i`` can
reach ``s`` and ``r_i(s)`` the least time from ``s`` to rest at 1; both come
from the arm's own time-optimal law, which is the fastest at every ``s``.
Taking, over every assignment of sides, the largest such bound and then the
least over assignments bounds every schedule from below. Obstacle points
are taken only from raster cells the chart certainly blocks, and components
split by the raster or left out (the smallest) only lower the bound.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from chart.coordination import CoordinationChart
from schedule.search import largest_components
from schedule.timelaw import TimeLaw

FloatArray = NDArray[np.float64]

#: Raster rows in s2 for the bound.
BOUND_ROWS = 200
#: At most this many (largest) obstacle components get a side of their own.
MAX_COMPONENTS = 8


def chart_lower_bound(chart: CoordinationChart, laws: tuple[TimeLaw, TimeLaw]) -> float:
    """Least duration any monotone collision-free schedule can have, s.

    Parameters
    ----------
    chart : CoordinationChart
    laws : tuple of TimeLaw
        Each arm's own time-optimal law at the full limits.

    Returns
    -------
    float
        At least ``max(T1*, T2*)``.
    """
    covered = chart.occupancy(cells2=BOUND_ROWS, conservative=False)
    edges = np.linspace(0.0, 1.0, BOUND_ROWS + 1)
    arrive1, remain1 = _times(laws[0], chart.s1)
    arrive2, remain2 = _times(laws[1], edges)
    labels, components = largest_components(covered, MAX_COMPONENTS)
    sides = []
    for component in components:
        i, j = np.nonzero(labels == component)
        # Cell (i, j) is blocked at column i over [edge j, edge j + 1] and at column i + 1 likewise.
        above_left = float(np.max(arrive1[i] + remain2[j + 1]))
        below_right = float(np.max(arrive2[j] + remain1[i + 1]))
        sides.append((above_left, below_right))
    floor = max(laws[0].duration, laws[1].duration)
    if not sides:
        return floor
    return max(floor, min(max(choice) for choice in itertools.product(*sides)))


def _times(law: TimeLaw, s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Earliest arrival at each ``s`` and least remaining time from it, s."""
    arrive = np.array([law.time_at(float(v)) for v in s]) - law.start
    return arrive, law.duration - arrive
