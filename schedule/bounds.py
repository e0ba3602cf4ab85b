"""A lower bound on the duration of any schedule, from the chart obstacles.

A monotone curve from (0, 0) to (1, 1) splits the chart in two, so every
connected obstacle lies wholly above-left or wholly below-right of it.
Above-left, for each obstacle point ``(a, b)`` robot 2 reaches ``s2 = b``
only after robot 1 has passed ``s1 = a``: ``T >= t1(a) + r2(b)``. Below-right,
``T >= t2(b) + r1(a)``. Here ``t_i(s)`` is a lower bound on the time arm
``i`` needs to reach ``s`` from rest and ``r_i(s)`` one on the time from ``s``
to rest at 1, whatever it did before: both come from
:func:`~coordchart.schedule.reachability.law_bound`, which bounds every feasible law
of the arm's path (waiting only adds time). Taking, over every assignment of
sides, the largest such bound and then the least over assignments bounds
every schedule from below. Obstacle points are taken only from raster cells
the chart certainly blocks, and components split by the raster or left out
(the smallest) only lower the bound.
"""

from __future__ import annotations

import itertools

import numpy as np
from coordchart.chart.coordination import CoordinationChart
from coordchart.schedule.reachability import TimeBound
from coordchart.schedule.search import largest_components

#: Raster rows in s2 for the bound.
BOUND_ROWS = 200
#: At most this many (largest) obstacle components get a side of their own.
MAX_COMPONENTS = 8


def chart_lower_bound(chart: CoordinationChart, bounds: tuple[TimeBound, TimeBound]) -> float:
    """Least duration any monotone collision-free schedule can have, s.

    Parameters
    ----------
    chart : CoordinationChart
    bounds : tuple of TimeBound
        Each arm's provable time bounds.

    Returns
    -------
    float
        At least the larger of the two arms' own lower bounds.
    """
    covered = chart.occupancy(cells2=BOUND_ROWS, conservative=False)
    edges = np.linspace(0.0, 1.0, BOUND_ROWS + 1)
    arrive1, remain1 = bounds[0].arrival(chart.s1), bounds[0].remaining(chart.s1)
    arrive2, remain2 = bounds[1].arrival(edges), bounds[1].remaining(edges)
    labels, components = largest_components(covered, MAX_COMPONENTS)
    sides = []
    for component in components:
        i, j = np.nonzero(labels == component)
        # Cell (i, j) is blocked at column i over [edge j, edge j + 1] and at column i + 1 likewise.
        above_left = float(np.max(arrive1[i] + remain2[j + 1]))
        below_right = float(np.max(arrive2[j] + remain1[i + 1]))
        sides.append((above_left, below_right))
    floor = max(bounds[0].duration, bounds[1].duration)
    if not sides:
        return floor
    return max(floor, min(max(choice) for choice in itertools.product(*sides)))
