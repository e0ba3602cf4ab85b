"""Global search on the chart: the monotone routes around its obstacles.

A route fixes, for every chart obstacle, which arm passes first (the curve
runs below-right of it: robot 1 first; above-left: robot 2 first). For each
route a dynamic programme on the conservative raster finds the monotone
staircase of least estimated time, which is simplified, smoothed into a
:class:`~coordchart.schedule.model.curves.MonotoneCurve` and checked against the exact slack (link gap minus clearance).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...chart.coordination import CoordinationChart
from ...chart.scenario import Scenario
from ...chart.types import BoolArray, FloatArray
from ..checking.acceptance import planning_standoff
from ..model.curves import MonotoneCurve

#: Raster cells per axis for the search.
SEARCH_CELLS = 200
#: Obstacles smaller than this many cells are merged into no route decision of their own.
MIN_OBSTACLE_CELLS = 4
#: At most this many obstacles get a route decision (2**n routes).
MAX_DECISIONS = 5


@dataclass(frozen=True)
class Route:
    """One homotopy class of monotone curves, with its best staircase curve.

    Parameters
    ----------
    passes : tuple of int
        Per decided obstacle (ordered by first column), the arm that passes
        it first (1 or 2).
    cost : float
        Estimated duration of the staircase, s (each arm at its own average speed).
    curve : MonotoneCurve
        Smoothed collision-free curve of the route.
    """

    passes: tuple[int, ...]
    cost: float
    curve: MonotoneCurve

    @property
    def label(self) -> str:
        """``"route 1-2"``: which arm passes first at each obstacle."""
        return "route " + ("-".join(str(p) for p in self.passes) or "free")


def find_routes(scenario: Scenario, chart: CoordinationChart, speeds: tuple[float, float]) -> list[Route]:
    """All feasible routes, cheapest first.

    Parameters
    ----------
    scenario : Scenario
    chart : CoordinationChart
    speeds : tuple of float
        ``(T1*, T2*)``: each arm's own duration, s, which prices a step in ``s1`` or ``s2``.
    """
    blocked = chart.occupancy(cells2=SEARCH_CELLS, conservative=True, cells1=SEARCH_CELLS)
    labels, ids = largest_components(blocked, MAX_DECISIONS, MIN_OBSTACLE_CELLS)
    ids.sort(key=lambda c: int(np.nonzero(labels == c)[0].min()))
    routes = []
    for passes in itertools.product((1, 2), repeat=len(ids)):
        free = ~blocked & ~_route_barriers(labels, ids, passes)
        staircase = cheapest_staircase(free, speeds)
        if staircase is None:
            continue
        cells, cost = staircase
        curve = smooth_curve(scenario, free, cells)
        if curve is not None:
            routes.append(Route(tuple(passes), cost, curve))
    return sorted(routes, key=lambda r: r.cost)


def largest_components(blocked: BoolArray, most: int, min_cells: int = 1) -> tuple[NDArray[np.int_], list[int]]:
    """Connected blocked regions of a raster: the label image and the labels of the ``most`` largest.

    Regions smaller than ``min_cells`` are left out.
    """
    labels = label_regions(blocked)
    sizes = np.bincount(labels.ravel())[1:]
    return labels, [int(k) + 1 for k in np.argsort(-sizes, kind="stable")[:most] if sizes[k] >= min_cells]


def label_regions(mask: BoolArray) -> NDArray[np.int_]:
    """Label the 4-connected regions of a raster ``1, 2, ...`` in raster order; 0 outside ``mask``.

    Every cell takes the least index among itself and its masked
    neighbours, then jumps to its label's label, until nothing changes
    (label propagation with pointer jumping: a few dozen array passes for a
    200 x 200 raster).
    """
    outside = mask.size
    index = np.arange(mask.size).reshape(mask.shape)
    label = np.where(mask, index, outside)
    while True:
        least = label.copy()
        for axis in (0, 1):
            for shift in (1, -1):
                neighbour = np.roll(label, shift, axis=axis)
                edge = [slice(None)] * 2
                edge[axis] = slice(0, 1) if shift == 1 else slice(-1, None)
                neighbour[tuple(edge)] = outside  # no wrap-around
                least = np.minimum(least, neighbour)
        least = np.where(mask, least, outside)
        flat = least.ravel()
        inside = flat < outside
        flat[inside] = flat[flat[inside]]
        if np.array_equal(least, label):
            break
        label = least
    _, numbered = np.unique(label.ravel(), return_inverse=True)
    numbered = numbered.reshape(mask.shape) + 1
    return np.where(mask, numbered, 0)


def _route_barriers(labels: NDArray[np.int_], ids: list[int], passes: tuple[int, ...]) -> BoolArray:
    """Cells a route forbids: above an obstacle robot 1 passes first, below one robot 2 passes first."""
    barrier = np.zeros(labels.shape, dtype=bool)
    rows = np.arange(labels.shape[1])
    for component, first in zip(ids, passes, strict=True):
        mine = labels == component
        present = mine.any(axis=1)
        lowest = np.where(present, np.argmax(mine, axis=1), labels.shape[1])
        highest = np.where(present, labels.shape[1] - 1 - np.argmax(mine[:, ::-1], axis=1), -1)
        if first == 1:
            barrier |= present[:, None] & (rows[None, :] >= lowest[:, None])
        else:
            barrier |= present[:, None] & (rows[None, :] <= highest[:, None])
    return barrier


def cheapest_staircase(free: BoolArray, speeds: tuple[float, float]) -> tuple[NDArray[np.int_], float] | None:
    """Least-cost monotone cell path from cell (0, 0) to the far corner.

    Steps go right (robot 1 alone, ``T1*/n1``), up (robot 2 alone,
    ``T2*/n2``) or diagonally through two free side cells (both, the larger
    of the two).

    Returns
    -------
    (cells, cost) or None
        ``cells`` shape (m, 2) of raster indices; ``None`` if unreachable.
    """
    n1, n2 = free.shape
    step1, step2 = speeds[0] / n1, speeds[1] / n2
    step12 = max(step1, step2)
    cost = np.full(free.shape, np.inf)
    index = np.arange(n2)
    for i in range(n1):
        entry = np.full(n2, np.inf)
        if i == 0:
            entry[0] = 0.0
        else:
            entry = cost[i - 1] + step1
            side = free[i - 1, 1:] & free[i, :-1]
            entry[1:] = np.minimum(entry[1:], np.where(side, cost[i - 1, :-1] + step12, np.inf))
        # Moving up inside a free run: cost[j] = min_{j' <= j in the run} entry[j'] + (j - j') * step2.
        shifted = entry - index * step2
        for start, stop in _free_runs(free[i]):
            cost[i, start:stop] = np.minimum.accumulate(shifted[start:stop]) + index[start:stop] * step2
    if not np.isfinite(cost[-1, -1]):
        return None
    return _backtrack(cost, free, (step1, step2, step12)), float(cost[-1, -1])


def _free_runs(column: BoolArray) -> list[tuple[int, int]]:
    """``(start, stop)`` of each run of free cells in a column."""
    edges = np.diff(np.concatenate([[0], column.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def _backtrack(cost: FloatArray, free: BoolArray, steps: tuple[float, float, float]) -> NDArray[np.int_]:
    i, j = cost.shape[0] - 1, cost.shape[1] - 1
    cells = [(i, j)]
    tol = 1e-9 * max(cost[-1, -1], 1.0)
    while (i, j) != (0, 0):
        options = []
        if i > 0 and j > 0 and free[i - 1, j] and free[i, j - 1]:
            options.append((cost[i - 1, j - 1] + steps[2], i - 1, j - 1))
        if i > 0:
            options.append((cost[i - 1, j] + steps[0], i - 1, j))
        if j > 0:
            options.append((cost[i, j - 1] + steps[1], i, j - 1))
        value, i, j = min(options)
        if value > cost[cells[-1]] + tol:
            raise RuntimeError("the staircase cannot be traced back")  # pragma: no cover - DP invariant
        cells.append((i, j))
    return np.array(cells[::-1])


def _segment_free(free: BoolArray, a: FloatArray, b: FloatArray) -> bool:
    n1, n2 = free.shape
    count = int(2 * max(abs(b[0] - a[0]) * n1, abs(b[1] - a[1]) * n2)) + 2
    t = np.linspace(0.0, 1.0, count)[:, None]
    pts = a + t * (b - a)
    i = np.clip((pts[:, 0] * n1).astype(int), 0, n1 - 1)
    j = np.clip((pts[:, 1] * n2).astype(int), 0, n2 - 1)
    return bool(free[i, j].all())


def smooth_curve(scenario: Scenario, free: BoolArray, cells: NDArray[np.int_]) -> MonotoneCurve | None:
    """A smooth monotone curve along a staircase, or ``None`` if none clears the arms.

    Greedy shortcutting keeps the fewest staircase points whose straight
    chords stay in free cells; the PCHIP curve through them is checked on the
    slack, and refined back toward the staircase where it fails.
    """
    n1, n2 = free.shape
    centres = (cells + 0.5) / np.array([n1, n2])
    points = np.vstack([[0.0, 0.0], centres, [1.0, 1.0]])
    for _ in range(4):
        keep = _shortcut(free, points)
        curve = MonotoneCurve(points[keep])
        s = curve.evaluate(np.linspace(0.0, 1.0, 1500))[0]
        if scenario.slack(s[:, 0], s[:, 1]).min() >= planning_standoff(scenario):
            return curve
        free = _eroded(free)
    return None


def _eroded(free: BoolArray) -> BoolArray:
    """Free cells with free neighbours, so shortcuts keep away from obstacles."""
    blocked = ~free
    grown = blocked.copy()
    grown[1:] |= blocked[:-1]
    grown[:-1] |= blocked[1:]
    grown[:, 1:] |= blocked[:, :-1]
    grown[:, :-1] |= blocked[:, 1:]
    eroded = ~grown
    eroded[0, 0] = eroded[-1, -1] = True
    return eroded


def _shortcut(free: BoolArray, points: FloatArray) -> list[int]:
    keep = [0]
    while keep[-1] < len(points) - 1:
        a = keep[-1]
        b = len(points) - 1
        while b > a + 1 and not _segment_free(free, points[a], points[b]):
            b = max(a + 1, a + (b - a) // 2) if b - a > 8 else b - 1
        keep.append(b)
    return keep
