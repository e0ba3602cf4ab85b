"""The coordination chart (seed Section 4) and its monotone connectivity.

For each column ``s1``, robot 1's links grown by both radii and the clearance
are the obstacle; robot 2 shrinks to its end-effector on its path, and the
collision intervals ``[s2_start, s2_end]`` are the path's intersection with
the virtual obstacle of those links (Theorem 1: the end-effector is inside
exactly when robot 2's links touch the grown links).

Interval ends are certified, not merely sampled: the signed gap between the
arms (negative by the penetration depth where line links cross, so that zero
safe distance has sign changes too) changes with ``s2`` no faster than the
fastest point of robot 2's links, so a grid cell whose two end values are far
enough from zero provably holds no crossing; other cells are split until they
do or a sign change is bracketed, and brackets are bisected to
:data:`END_TOLERANCE`. Where the gap is zero to rounding at both ends of a
cell (a link end resting on the other arm, a shared point) halving would
never certify it; such cells stop at :data:`TOUCH_CELL` and are blocked.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .outlines import outlines, regions
from .scenario import Scenario
from .types import BoolArray, FloatArray
from .virtual import Obstacle, VirtualObstacle, links_obstacle

#: Interval ends are bisected to this width in s2.
END_TOLERANCE = 1e-9
#: Safety factor on the sampled speed bound (the speed is sampled, not maximized exactly).
SPEED_SAFETY = 1.25
#: Gaps within this share of the cell's size of zero are touching: rounding cannot sign them.
TOUCH_RELATIVE = 1e-12
#: Width in s2 at which a cell touching at both ends is blocked instead of split (bounds the work
#: at K / TOUCH_CELL cells where the gap stays zero over a range).
TOUCH_CELL = 2.0**-12
#: Gaps evaluated per batch: bounds the temporary arrays however many cells are refined.
BATCH = 2**15


@dataclass(frozen=True)
class CoordinationChart:
    """Collision intervals of ``s2`` for each sampled ``s1``.

    Parameters
    ----------
    s1 : ndarray, shape (K,)
        Column positions, increasing from 0 to 1.
    intervals : tuple of ndarray, shape (m_k, 2)
        For column ``k``, the sorted disjoint closed intervals of ``s2`` where
        the arms collide.
    name : str
        Scenario name, for plots and reports.
    """

    s1: FloatArray
    intervals: tuple[FloatArray, ...]
    name: str = "scenario"
    _occupancy_cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def columns(self) -> int:
        """Number of columns K."""
        return len(self.s1)

    def is_free(self) -> bool:
        """Whether no column holds any collision interval."""
        return all(len(iv) == 0 for iv in self.intervals)

    def blocked(self, k: int, s2: FloatArray) -> BoolArray:
        """Whether ``s2`` values (any shape) fall in an interval of column ``k``."""
        s2 = np.asarray(s2, dtype=float)
        inside = np.zeros(s2.shape, dtype=bool)
        for lo, hi in self.intervals[k]:
            inside |= (s2 >= lo) & (s2 <= hi)
        return inside

    def collides(self, s1: FloatArray, s2: FloatArray) -> BoolArray:
        """Whether points ``(s1, s2)`` (same shape) are blocked in either column bracketing ``s1``.

        Conservative between columns: a fast screen for planning; schedules
        are still checked on the exact geometry and verified.
        """
        s1, s2 = np.broadcast_arrays(np.asarray(s1, dtype=float), np.asarray(s2, dtype=float))
        table = self._interval_table()
        position = np.clip(s1, 0.0, 1.0) * (self.columns - 1)
        blocked = np.zeros(s1.shape, dtype=bool)
        for column in (np.floor(position), np.ceil(position)):
            bounds = table[column.astype(int)]
            blocked |= ((s2[..., None] >= bounds[..., 0]) & (s2[..., None] <= bounds[..., 1])).any(axis=-1)
        return blocked

    def _interval_table(self) -> FloatArray:
        """Intervals padded with empty ones into one array, shape (K, max m, 2)."""
        if "table" not in self._occupancy_cache:
            width = max((len(iv) for iv in self.intervals), default=0) or 1
            table = np.tile(np.array([np.inf, -np.inf]), (self.columns, width, 1))
            for k, column in enumerate(self.intervals):
                table[k, : len(column)] = column
            self._occupancy_cache["table"] = table
        return self._occupancy_cache["table"]

    def column_cells(self, edges: FloatArray) -> tuple[BoolArray, BoolArray]:
        """Per column, which ``s2`` cells touch an interval and which lie wholly inside one.

        Parameters
        ----------
        edges : ndarray, shape (n + 1,)
            Cell edges in s2.

        Returns
        -------
        touched, covered : ndarray of bool, shape (K, n)
        """
        n = len(edges) - 1
        touched = np.zeros((self.columns, n), dtype=bool)
        covered = np.zeros((self.columns, n), dtype=bool)
        for k, column in enumerate(self.intervals):
            for lo, hi in column:
                first = max(int(np.searchsorted(edges, lo, side="right")) - 1, 0)
                last = min(int(np.searchsorted(edges, hi, side="left")), n)
                touched[k, first:last] = True
                inside = (edges[:-1] >= lo) & (edges[1:] <= hi)
                covered[k] |= inside
        return touched, covered

    def occupancy(self, cells2: int | None = None, conservative: bool = True, cells1: int | None = None) -> BoolArray:
        """Raster of blocked cells at any resolution.

        Cell ``(i, j)`` spans ``s1`` over the ``i``-th of ``cells1`` equal cells
        and ``s2`` over the ``j``-th of ``cells2``. It is judged on every column
        inside it and the two bracketing it. Conservative: blocked when any
        of those columns touches it (free cells are free at all of them).
        Optimistic: blocked only when all of them cover it.

        Returns
        -------
        ndarray of bool, shape (cells1, cells2)
        """
        cells1 = cells1 or self.columns - 1
        cells2 = cells2 or cells1
        key = (cells1, cells2, conservative)
        if key not in self._occupancy_cache:
            touched, covered = self.column_cells(np.linspace(0.0, 1.0, cells2 + 1))
            gaps = self.columns - 1
            first = np.floor(np.arange(cells1) * gaps / cells1 + 1e-9).astype(int)
            last = np.ceil(np.arange(1, cells1 + 1) * gaps / cells1 - 1e-9).astype(int)
            marks = touched if conservative else covered
            counts = np.vstack([np.zeros((1, cells2), dtype=int), np.cumsum(marks, axis=0)])
            inside = counts[last + 1] - counts[first]
            raster = inside > 0 if conservative else inside == (last - first + 1)[:, None]
            self._occupancy_cache[key] = raster
        return self._occupancy_cache[key]

    def outlines(self) -> list[FloatArray]:
        """Closed outlines ``(s1, s2)`` of the chart obstacles, one per chain of overlapping intervals
        (:func:`~coordchart.chart.outlines.outlines`).

        Returns
        -------
        list of ndarray, shape (m, 2)
        """
        return outlines(self.s1, self.intervals)

    def regions(self) -> list[FloatArray]:
        """Closed polygons ``(s1, s2)`` whose union is the drawn chart obstacles
        (:func:`~coordchart.chart.outlines.regions`).

        Returns
        -------
        list of ndarray, shape (m, 2)
        """
        return regions(self.s1, self.intervals)

    def signed_distance(self, s2: FloatArray, column_step: int = 1) -> tuple[FloatArray, FloatArray]:
        """Euclidean signed distance to the chart obstacles, negative inside.

        Exact for the column-sampled chart: per column the distance along
        ``s2`` follows from the interval ends; across columns the 2D distance is
        the least ``hypot(ds1, ds2)`` over columns.

        Parameters
        ----------
        s2 : ndarray, shape (n,)
            Rows at which to evaluate.
        column_step : int
            Use every ``column_step``-th column.

        Returns
        -------
        s1, distance : ndarray, shapes (K',) and (K', n)
        """
        s1 = self.s1[::column_step]
        columns = self.intervals[::column_step]
        s2 = np.asarray(s2, dtype=float)
        to_obstacle = np.stack([_distance_to_set(s2, iv) for iv in columns])
        to_free = np.stack([_distance_to_set(s2, _complement(iv)) for iv in columns])
        outside = _spread(s1, to_obstacle)
        inside = _spread(s1, to_free)
        return s1, np.where(to_obstacle > 0.0, outside, -inside)

    def to_json(self) -> dict:
        """The ``chart.json`` object of SCENARIO.md."""
        return {
            "s1": [float(v) for v in self.s1],
            "intervals": [[[float(a), float(b)] for a, b in iv] for iv in self.intervals],
        }

    def connectivity(self) -> Connectivity:
        """Whether a monotone collision-free curve joins (0, 0) to (1, 1)."""
        return monotone_connectivity(self)


def _distance_to_set(s2: FloatArray, intervals: FloatArray) -> FloatArray:
    """Distance along s2 from each ``s2`` to a union of closed intervals (inf if empty)."""
    if len(intervals) == 0:
        return np.full(s2.shape, np.inf)
    lo, hi = intervals[:, 0][:, None], intervals[:, 1][:, None]
    gap = np.maximum(np.maximum(lo - s2, s2 - hi), 0.0)
    return gap.min(axis=0)


def _complement(intervals: FloatArray) -> FloatArray:
    """Free intervals of [0, 1] between the given collision intervals (unbounded beyond)."""
    if len(intervals) == 0:
        return np.array([[-np.inf, np.inf]])
    edges = np.concatenate([[-np.inf], intervals.ravel(), [np.inf]]).reshape(-1, 2)
    return edges[edges[:, 1] > edges[:, 0]]


def _spread(s1: FloatArray, along: FloatArray) -> FloatArray:
    """Least ``hypot(s1_k - s1_k', along[k'])`` over ``k'``, shape of ``along``."""
    result = np.empty_like(along)
    finite = np.where(np.isfinite(along), along, 1e3)
    for k in range(len(s1)):
        result[k] = np.sqrt((s1[k] - s1)[:, None] ** 2 + finite**2).min(axis=0)
    return result


@dataclass(frozen=True)
class Connectivity:
    """Monotone connectivity of the chart from (0, 0) to (1, 1).

    Parameters
    ----------
    connected : bool
        A monotone curve through cells free at their bounding columns exists.
    blocked : bool
        Not even the optimistic raster holds a monotone curve: no
        collision-free monotone coordination exists.
    message : str
        One sentence; for ``blocked``, why.
    """

    connected: bool
    blocked: bool
    message: str


def monotone_reachable(free: BoolArray, diagonal: bool = False) -> BoolArray:
    """Cells reachable from cell (0, 0) by steps that never decrease either index.

    Parameters
    ----------
    free : ndarray of bool, shape (n1, n2)
    diagonal : bool
        Also allow steps through a shared corner, ``(i-1, j-1) -> (i, j)``.

    Returns
    -------
    ndarray of bool, shape (n1, n2)
    """
    n1, n2 = free.shape
    reach = np.zeros_like(free)
    index = np.arange(n2)
    previous = index == 0  # a virtual column before the first, entering at cell (0, 0) only
    for i in range(n1):
        seeds = free[i] & previous
        if diagonal and i > 0:
            seeds[1:] |= free[i, 1:] & previous[:-1]
        last_seed = np.maximum.accumulate(np.where(seeds, index, -1))
        last_block = np.maximum.accumulate(np.where(~free[i], index, -1))
        reach[i] = free[i] & (last_seed > last_block)
        previous = reach[i]
    return reach


def monotone_connectivity(chart: CoordinationChart) -> Connectivity:
    """Decide whether (0, 0) and (1, 1) are joined by a monotone free curve, and say why not."""
    conservative = ~chart.occupancy(conservative=True)
    if monotone_reachable(conservative)[-1, -1]:
        return Connectivity(True, False, "a monotone collision-free coordination exists")
    optimistic = ~chart.occupancy(conservative=False)
    forward = monotone_reachable(optimistic, diagonal=True)
    if forward[-1, -1]:
        message = "the chart is too coarse to decide whether a monotone collision-free coordination exists"
        return Connectivity(False, False, message)
    backward = monotone_reachable(optimistic[::-1, ::-1], diagonal=True)[::-1, ::-1]
    return Connectivity(False, True, _explain(forward, backward))


def _explain(forward: BoolArray, backward: BoolArray) -> str:
    n1, n2 = forward.shape
    if not forward[0, 0]:
        return "no monotone collision-free coordination exists: the arms collide as soon as they leave the start"
    if not backward[-1, -1]:
        return "no monotone collision-free coordination exists: the arms collide just before the goal"
    rows, cols = np.nonzero(backward)
    near1, near2 = rows.min() / n1, cols.min() / n2
    rows, cols = np.nonzero(forward)
    far1, far2 = (rows.max() + 1) / n1, (cols.max() + 1) / n2
    if backward.sum() <= forward.sum():
        return (
            "no monotone collision-free coordination exists: the goal (1, 1) is enclosed; every monotone way into it "
            f"starts beyond s1 = {near1:.3f}, s2 = {near2:.3f}, and no monotone curve from the start gets there"
        )
    return (
        "no monotone collision-free coordination exists: the start is enclosed; no monotone curve from it gets "
        f"beyond s1 = {far1:.3f}, s2 = {far2:.3f} without one arm moving backward"
    )


def build_chart(scenario: Scenario, columns: int = 401, samples: int = 129) -> CoordinationChart:
    """Build the coordination chart of a scenario.

    Parameters
    ----------
    scenario : Scenario
    columns : int
        Number of ``s1`` columns, uniform on [0, 1] (K).
    samples : int
        Initial uniform ``s2`` samples per column before certified refinement.

    Returns
    -------
    CoordinationChart
        Interval ends accurate to :data:`END_TOLERANCE` in ``s2``. Where the
        gap stays zero to rounding (touching) the stretch is blocked whole, so
        a free gap inside it narrower than :data:`TOUCH_CELL` may be lost.
    """
    s1 = np.linspace(0.0, 1.0, columns)
    s2 = np.linspace(0.0, 1.0, samples)
    gap = _LinkGap.of(scenario, s1)
    grid = gap.grid(s2)
    k_idx = np.repeat(np.arange(columns), samples - 1)
    a, b = np.tile(s2[:-1], columns), np.tile(s2[1:], columns)
    brackets, touching = _certify(gap, k_idx, a, b, grid[:, :-1].ravel(), grid[:, 1:].ravel())
    column_of_root, roots = _bisect(gap, *brackets)
    per_column = np.split(roots, np.searchsorted(column_of_root, np.arange(1, columns)))
    blocked = _per_column(touching, columns)
    starts_inside = gap.inside(grid[:, 0])
    intervals = tuple(
        _union(_intervals(r, bool(inside)), cells)
        for r, inside, cells in zip(per_column, starts_inside, blocked, strict=True)
    )
    return CoordinationChart(s1, intervals, scenario.name)


@dataclass(frozen=True)
class _LinkGap:
    """The signed gap between robot 1's grown links at the chart columns and robot 2 on its path.

    Parameters
    ----------
    scenario : Scenario
    cores : ndarray, shape (K, 2, 2, 2)
        Robot 1's two link segments at each column, length unit.
    grow : float
        Robot 1's radius plus the clearance, length unit.
    speed : float
        Upper bound of ``|d gap / d s2|``, length unit.
    touch : float
        Gaps no further than this from zero count as touching, length unit.
    """

    scenario: Scenario
    cores: FloatArray
    grow: float
    speed: float
    touch: float

    @classmethod
    def of(cls, scenario: Scenario, s1: FloatArray) -> _LinkGap:
        """The gap at columns ``s1`` (shape (K,))."""
        arm1, arm2 = scenario.arms
        grow = arm1.radius + scenario.clearance
        cores = links_obstacle(arm1, scenario.robots[0].positions(s1), grow).cores
        # Rounding in the distances grows with the coordinates' magnitude, not with the links alone.
        size = max(float(np.abs(arm.base_array).max()) + sum(arm.links) for arm in (arm1, arm2))
        return cls(scenario, cores, grow, link_speed_bound(scenario), TOUCH_RELATIVE * size)

    def __call__(self, column: NDArray[np.intp], s2: FloatArray) -> FloatArray:
        """Gap at pairs ``(s1[column], s2)`` (both shape (n,)), length unit."""
        robot2 = self.scenario.robots[1]
        parts = [
            self.at_joints(column[i : i + BATCH], robot2.positions(s2[i : i + BATCH]))
            for i in range(0, len(column), BATCH)
        ]
        return np.concatenate(parts) if parts else np.empty(0)

    def at_joints(self, column: NDArray[np.intp], q2: FloatArray) -> FloatArray:
        """Gap at columns ``column`` (shape (n,)) against robot 2 at joints ``q2`` (shape (n, 2))."""
        obstacle = Obstacle("links", self.cores[column], self.grow)
        return VirtualObstacle(self.scenario.arms[1], obstacle).gap_at_joints(q2)

    def grid(self, s2: FloatArray) -> FloatArray:
        """Gap or a lower bound of it at every column and ``s2`` (shape (N,)), shape (K, N).

        Exact wherever the bound is too small to certify a cell of the grid:
        far pairs keep the cheap bound, which is positive and large enough.
        """
        arm2 = self.scenario.arms[1]
        q2 = self.scenario.robots[1].positions(s2)
        grid = _margin_lower_bound(self.cores, links_obstacle(arm2, q2, 0.0).cores, self.grow + arm2.radius)
        near = np.nonzero(grid < self.speed / (len(s2) - 1))
        grid[near] = self.at_joints(near[0], q2[near[1]])
        return grid

    def inside(self, gap: FloatArray) -> BoolArray:
        """Whether gaps are collisions (below zero beyond rounding)."""
        return gap < -self.touch

    def touching(self, gap: FloatArray) -> BoolArray:
        """Whether gaps are zero to rounding."""
        return np.abs(gap) <= self.touch


def _margin_lower_bound(cores1: FloatArray, cores2: FloatArray, grow: float) -> FloatArray:
    """Cheap lower bound of the signed link gap for every column/sample pair, shape (K, N).

    Two segments are no closer than their midpoints' distance less both half
    lengths; nor do they overlap deeper than that, since their difference set
    lies in the disc of that radius about the midpoints' difference.
    """
    mid1, half1 = cores1.mean(axis=-2), 0.5 * np.linalg.norm(np.diff(cores1, axis=-2)[..., 0, :], axis=-1)
    mid2, half2 = cores2.mean(axis=-2), 0.5 * np.linalg.norm(np.diff(cores2, axis=-2)[..., 0, :], axis=-1)
    delta = mid1[:, None, :, None, :] - mid2[None, :, None, :, :]
    bound = np.hypot(delta[..., 0], delta[..., 1]) - half1[:, None, :, None] - half2[None, :, None, :]
    return bound.reshape(*bound.shape[:2], -1).min(axis=-1) - grow


def link_speed_bound(scenario: Scenario) -> float:
    """Upper bound of how fast any point of robot 2's links moves per unit ``s2`` (length unit)."""
    robot2 = scenario.robots[1]
    s = np.linspace(0.0, 1.0, 4097)
    _, dq, _ = robot2.evaluate(s)
    elbow_speed = robot2.arm.links[0] * np.abs(dq[:, 0]).max()
    return SPEED_SAFETY * max(elbow_speed, robot2.path.length)


Cells = tuple[NDArray[np.intp], FloatArray, FloatArray]


def _certify(
    gap: _LinkGap, k: NDArray[np.intp], a: FloatArray, b: FloatArray, ma: FloatArray, mb: FloatArray
) -> tuple[tuple[NDArray[np.intp], FloatArray, FloatArray, FloatArray], Cells]:
    """Split grid cells until each is certified crossing-free, brackets a sign change, or touches.

    Parameters
    ----------
    gap : _LinkGap
    k : ndarray of int, shape (n,)
        Column of each cell.
    a, b : ndarray, shape (n,)
        Cell ends in ``s2``.
    ma, mb : ndarray, shape (n,)
        Gap (or a lower bound where it certifies) at the cell ends, length unit.

    Returns
    -------
    brackets : tuple (column, a, b, gap at a) of ndarray, shape (m,)
        Cells whose ends lie on either side of a collision boundary.
    touching : tuple (column, a, b) of ndarray, shape (t,)
        Cells no wider than :data:`TOUCH_CELL` touching at both ends, blocked conservatively.
    """
    found: list[tuple[FloatArray, ...]] = []
    touching: list[tuple[FloatArray, ...]] = []
    while k.size:
        width = b - a
        crossing = gap.inside(ma) != gap.inside(mb)
        flat = ~crossing & gap.touching(ma) & gap.touching(mb) & (width <= TOUCH_CELL)
        found.append((k[crossing], a[crossing], b[crossing], ma[crossing]))
        touching.append((k[flat], a[flat], b[flat]))
        uncertain = ~(crossing | flat) & (np.abs(ma) + np.abs(mb) <= gap.speed * width) & (width > END_TOLERANCE)
        k, a, b, ma, mb = k[uncertain], a[uncertain], b[uncertain], ma[uncertain], mb[uncertain]
        mid = 0.5 * (a + b)
        mm = gap(k, mid)
        k = np.concatenate([k, k])
        a, b = np.concatenate([a, mid]), np.concatenate([mid, b])
        ma, mb = np.concatenate([ma, mm]), np.concatenate([mm, mb])
    brackets = tuple(np.concatenate(parts) for parts in zip(*found, strict=True))
    touches = tuple(np.concatenate(parts) for parts in zip(*touching, strict=True))
    return brackets, touches  # type: ignore[return-value]  # zip(*) loses the tuples' arity


def _bisect(
    gap: _LinkGap, k: NDArray[np.intp], a: FloatArray, b: FloatArray, ma: FloatArray
) -> tuple[NDArray[np.intp], FloatArray]:
    """Bisect sign-change brackets to :data:`END_TOLERANCE`; returns (column, root) sorted, shapes (m,)."""
    while k.size and np.max(b - a) > END_TOLERANCE:
        mid = 0.5 * (a + b)
        mm = gap(k, mid)
        same = gap.inside(mm) == gap.inside(ma)
        a, ma = np.where(same, mid, a), np.where(same, mm, ma)
        b = np.where(same, b, mid)
    roots = 0.5 * (a + b)
    order = np.lexsort((roots, k))
    return k[order], roots[order]


def _per_column(cells: Cells, columns: int) -> list[FloatArray]:
    """Cells ``(column, a, b)`` grouped by column, each sorted, shapes (m_k, 2)."""
    k, a, b = cells
    order = np.lexsort((a, k))
    bounds = np.column_stack([a, b])[order]
    return np.split(bounds, np.searchsorted(k[order], np.arange(1, columns)))


def _intervals(roots: FloatArray, starts_inside: bool) -> FloatArray:
    """Collision intervals from the sorted sign changes of one column."""
    edges = np.concatenate([[0.0] if starts_inside else [], roots])
    if len(edges) % 2:
        edges = np.concatenate([edges, [1.0]])
    return edges.reshape(-1, 2)


def _union(intervals: FloatArray, cells: FloatArray) -> FloatArray:
    """Sorted disjoint union of intervals and blocked cells, shape (m, 2).

    Pieces apart by no more than twice :data:`END_TOLERANCE` join: ends are
    only that accurate, and a link passing exactly over the other arm's elbow
    zeroes the penetration depth for an instant, which must not cut a
    collision interval in two.
    """
    pieces = np.concatenate([intervals, cells])
    if len(pieces) < 2:
        return pieces
    pieces = pieces[np.argsort(pieces[:, 0], kind="stable")]
    reach = np.maximum.accumulate(pieces[:, 1])
    starts = np.flatnonzero(np.concatenate([[True], pieces[1:, 0] > reach[:-1] + 2.0 * END_TOLERANCE]))
    return np.column_stack([pieces[starts, 0], np.maximum.reduceat(pieces[:, 1], starts)])
