"""Position-based handshakes: wait conditions that keep every monotone execution clear, whatever the timing.

A handshake says "robot ``waiting`` does not pass ``wait_at`` until robot
``until`` has passed ``passed``". Together they form a staircase around each
chart obstacle on the side the plan passes it, so any execution that respects
them stays out of the obstacles.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...chart.cell import Cell
from ...chart.coordination import CoordinationChart
from ...chart.scenario import Scenario
from ...chart.types import FloatArray
from ..model.motion import Motion
from ..model.timelaw import ArmLaw
from ..planning.baselines import shared_zones, unsafe_boxes
from .margin import PlanTable

#: Raster cells per axis of the chart obstacles the handshake staircases enclose.
HANDSHAKE_CELLS = 400
#: Extra cells between a staircase corner and the obstacle it encloses (the raster reads the chart between columns).
HANDSHAKE_PAD = 1
#: Handshake pairs per chart obstacle written by the command line.
PAIRS = 8


@dataclass(frozen=True)
class Handshake:
    """Robot ``waiting`` does not move past ``s = wait_s`` until robot ``until`` has reached ``s >= passed_s``.

    Parameters
    ----------
    waiting, until : int
        Robot numbers from 1 (as in the files).
    wait_s, passed_s : float
        Path positions, normalized arc length.
    wait_t, passed_t : float
        Planned times at which the arms reach those positions, s.
    slack : float
        Planned time between the ``until`` arm passing and the ``waiting`` arm
        leaving ``wait_s``, s. Negative: the plan itself enters the forbidden
        quadrant, so on time the waiting arm slows or stops here; below the
        arm's stopping time it still slows here (see the module's docstring).
    """

    waiting: int
    until: int
    wait_s: float
    passed_s: float
    wait_t: float
    passed_t: float
    slack: float

    def as_dict(self, scenario: Scenario | Cell) -> dict:
        """The ``handshakes.json`` entry: ``s``, joint angles ``q`` (rad) and planned time ``t`` (s) of both."""

        def point(robot: int, s: float, t: float) -> dict:
            q = scenario.robots[robot - 1].positions(np.array([s]))[0]
            return {"s": s, "q": [float(v) for v in q], "t": t}

        return {
            "waiting": self.waiting,
            "wait_at": point(self.waiting, self.wait_s, self.wait_t),
            "until": self.until,
            "passed": point(self.until, self.passed_s, self.passed_t),
        }


def handshakes(
    chart: CoordinationChart, motion: Motion, pairs: int = PAIRS, cells: int = HANDSHAKE_CELLS
) -> list[Handshake]:
    """Wait conditions, ``pairs`` per chart obstacle, that keep any monotone execution off every obstacle.

    Each obstacle is passed by the plan on one side (its route). If robot 1
    passes it first (the plan runs below-right), the obstacle's extent in
    ``s1`` is cut into ``pairs`` pieces; piece ``k`` gives the condition
    "robot 2 waits at ``b_k`` until ``s1 >= a_k``", with ``a_k`` just beyond
    the piece's right end and ``b_k`` just below the piece's lowest blocked
    point. Robot 2 first is the same with the axes exchanged. Each
    :attr:`Handshake.slack` says how long before the waiting arm leaves its
    wait point the plan meets the condition: a plan that passes an obstacle
    closer than the raster's cells (a minimum-time plan does, by design)
    has a negative slack there and, on time, slows at that handshake
    (:func:`replay` measures by how much).

    Proof of safety. The condition forbids the open quadrant
    ``Q_k = {s1 < a_k, s2 > b_k}``: robot 2 is never beyond ``b_k`` while robot
    1 is short of ``a_k`` (and once ``s1 >= a_k`` it stays so, the arms moving
    monotonically). Every obstacle point ``(x, y)`` lies in some piece ``k``:
    ``x < a_k`` and ``y > b_k``, so it lies in ``Q_k``. The union of the
    quadrants is a staircase enclosing the obstacle, and an execution that
    respects every condition never enters it, whatever its timing.
    No deadlock: an execution stuck with robot 2 held by ``Q = {s1 < a,
    s2 > b}`` and robot 1 held by ``R = {s2 < a', s1 > b'}`` sits at
    ``(b', b)`` with ``b' < a`` and ``b < a'``, so ``Q`` and ``R`` overlap; a
    monotone curve from (0, 0) to (1, 1) crossing ``s1 = b' + 0`` must then
    enter one of them, and the plan enters none when every slack is >= 0.

    The obstacles are the connected blocked regions of the chart's
    conservative raster (``cells`` per axis), padded by :data:`HANDSHAKE_PAD`
    cells. More pairs give a tighter staircase: fewer and shorter waits.

    Returns
    -------
    list of Handshake
        Empty on a free chart.
    """
    # scipy.ndimage costs about 0.3 s to import; only handshakes need it, not every solve's timing margin.
    from scipy import ndimage

    table = PlanTable.of(motion)
    obstacles = chart.occupancy(cells2=cells, conservative=True, cells1=cells)
    blocked = ndimage.binary_dilation(obstacles, iterations=HANDSHAKE_PAD)
    labels, count = ndimage.label(blocked)
    found: list[Handshake] = []
    for component in range(1, count + 1):
        mine = labels == component
        first = _passes_first(mine & obstacles, table)
        # Robot 2 first is robot 1 first on the transposed raster with the arms exchanged.
        raster, waiting = (mine, 1) if first == 0 else (mine.T, 0)
        found.extend(_handshake(table, waiting, *corner) for corner in _staircase(raster, pairs))
    return found


def _passes_first(mine: NDArray[np.bool_], table: PlanTable) -> int:
    """Which arm (0 or 1) the plan lets pass this raster obstacle first, by a vote of its cells.

    A cell lies above-left of the plan (robot 1 first) when, while robot 1 is
    at the cell's ``s1``, robot 2 stays below it, and below-right when robot 2
    is already beyond it. A minimum-time plan grazes its obstacles, so it may
    cross a cell of the raster or of its padding (neither side): those cells
    do not vote, and no single cell decides.
    """
    n1, n2 = mine.shape
    i, j = np.nonzero(mine)
    a, b = (i + 0.5) / n1, (j + 0.5) / n2
    first = np.clip(np.searchsorted(table.s[:, 0], a, side="left"), 0, len(table.t) - 1)
    last = np.clip(np.searchsorted(table.s[:, 0], a, side="right") - 1, 0, len(table.t) - 1)
    # Robot 2's positions from the first to the last instant robot 1 is at a (a stretch if robot 1 waits there).
    low = np.minimum(table.s[first, 1], table.s[last, 1])
    high = np.maximum(table.s[first, 1], table.s[last, 1])
    robot1_first, robot2_first = int((b > high).sum()), int((b < low).sum())
    return 0 if robot1_first >= robot2_first else 1


def _staircase(raster: NDArray[np.bool_], pairs: int) -> list[tuple[float, float]]:
    """Corners ``(b, a)`` of ``pairs`` quadrants ``{x < a, y > b}`` covering the raster's blocked cells.

    A quadrant covers one run of columns: ``a`` at the run's right edge and
    ``b`` at the lower edge of its lowest blocked cell. Starting from one run,
    the run and column whose split shrinks the union of the quadrants most is
    split, until there are ``pairs`` runs; a split only shrinks a quadrant
    (``a`` no larger, ``b`` no lower), so more pairs never forbid more.
    """
    n1, n2 = raster.shape
    present = raster.any(axis=1)
    columns = np.flatnonzero(present)
    low = np.where(present, np.argmax(raster, axis=1), n2)
    runs = [(int(columns[0]), int(columns[-1]))]
    while len(runs) < pairs:
        best = (
            min(
                (_forbidden_area(low, [*runs[:k], (i0, m - 1), (m, i1), *runs[k + 1 :]]), k, m)
                for k, (i0, i1) in enumerate(runs)
                for m in range(i0 + 1, i1 + 1)
                if low[i0:m].min() < n2 and low[m : i1 + 1].min() < n2
            )
            if any(i1 > i0 for i0, i1 in runs)
            else None
        )
        if best is None:
            break
        _, k, m = best
        i0, i1 = runs[k]
        runs[k : k + 1] = [(i0, m - 1), (m, i1)]
    return [(float(low[i0 : i1 + 1].min() / n2), float(min((i1 + 1) / n1, 1.0))) for i0, i1 in runs]


def _forbidden_area(low: NDArray[np.int_], runs: list[tuple[int, int]]) -> int:
    """Raster cells the quadrants of consecutive column runs forbid (a column is forbidden above the
    lowest ``b`` of the runs ending at or right of it)."""
    floors = np.minimum.accumulate(np.array([low[i0 : i1 + 1].min() for i0, i1 in runs])[::-1])[::-1]
    widths = np.array([i1 + 1 for _, i1 in runs]) - np.array([0] + [i1 + 1 for _, i1 in runs[:-1]])
    return int((widths * (len(low) - floors)).sum())


def _handshake(table: PlanTable, waiting: int, wait_s: float, passed_s: float) -> Handshake:
    until = 1 - waiting
    passed_t = float(max(table.first(until, np.array([passed_s]))[0], 0.0))
    wait_t = float(max(table.first(waiting, np.array([wait_s]))[0], 0.0))
    leaves = float(table.last(waiting, np.array([wait_s]))[0])
    return Handshake(waiting + 1, until + 1, wait_s, passed_s, wait_t, passed_t, leaves - passed_t)


def handshakes_json(scenario: Scenario | Cell, margin: float, found: list[Handshake]) -> dict:
    """The ``handshakes.json`` document (SCENARIO.md): the timing margin, s, and every condition."""
    return {"timing_margin": margin, "handshakes": [h.as_dict(scenario) for h in found]}


def interlock_handshakes(chart: CoordinationChart, motion: Motion, first: int) -> list[Handshake]:
    """Today's practice as one handshake: the other arm waits at its zone's entry until ``first`` has left its own.

    The zones are :func:`~coordchart.schedule.planning.baselines.shared_zones` (the projections of
    every chart obstacle), so the one quadrant this forbids encloses every
    obstacle; empty on a free chart.
    """
    zones = shared_zones(chart)
    if zones is None:
        return []
    return [_handshake(PlanTable.of(motion), 1 - first, zones[1 - first][0], zones[first][1])]


#: Planned slack (s) a merge of neighbouring handshakes may give up: the one merged waits at most this much
#: longer before it knows it may pass (a waiting arm brakes toward a wait point whose condition is unmet).
MERGE_LOSS = 2e-3
#: Planned slack (s) beyond which a handshake never makes its arm brake on time (longer than any stop).
AMPLE_SLACK = 0.1


def delay_handshakes(charts: Mapping[tuple[int, int], CoordinationChart], laws: Sequence[ArmLaw]) -> list[Handshake]:
    """Handshakes of a cell whose arms each run their own law from their own start (robot numbers from 1).

    Every pair ``(i, j)`` with obstacles is read as :func:`unsafe_boxes`:
    boxes of robot ``i`` between two chart columns while robot ``j`` is in a
    collision interval of either. The plan passes each box on one side; if
    robot ``i`` leaves the box's columns before robot ``j`` reaches its
    interval, the condition is "robot ``j`` waits at the interval's low end
    until robot ``i`` has reached the right column" (the quadrant above-left
    of the box's lower-right corner), and the other way round with the arms
    exchanged. Each box lies in its quadrant, so an execution that respects
    every condition keeps every pair off its chart's obstacles, whatever its
    timing. Of the quadrants of one pair and side, those inside another are
    dropped, and neighbours on the staircase are merged while the merged
    condition's planned slack is at most :data:`MERGE_LOSS` below the least
    of theirs, and at least half of it (or above :data:`AMPLE_SLACK`): fewer
    conditions, and on time hardly any more braking toward them.

    A plan that passes every box (arms on their own laws from start times
    chosen against these boxes) meets every condition before it is needed:
    each :attr:`Handshake.slack` is positive (the waiting arm's first planned
    time at its wait point after the other arm's first time at its
    position), so the planned times order every wait after what it waits
    for. A plan that grazes the true obstacles (the time-domain NLP's) may
    cut the corner of a box, which is read between chart columns: that box's
    condition is the side the plan comes closer to meeting, with a negative
    slack, and on time its arm slows there. Either way
    :func:`wait_for_cycle` tells whether any timing can deadlock.

    Parameters
    ----------
    charts : mapping
        The charts of the pairs that can collide, by arm indices ``(i, j)`` from 0, robot ``i`` on s1.
    laws : sequence of ArmLaw
        Each arm's law as run, its start included.
    """
    found: list[Handshake] = []
    for (i, j), chart in sorted(charts.items()):
        boxes = unsafe_boxes(chart, (laws[i], laws[j]))
        # Robot i first: robot j waits below the box until robot i is right of it (slack -delay_high), and the other
        # way round (slack delay_low); the side with the larger slack, which is the one the plan passes on if any.
        i_first = -boxes.delay_high >= boxes.delay_low
        found += _merged_staircase(laws, j, i, boxes.s2_low[i_first], boxes.s1_high[i_first])
        found += _merged_staircase(laws, i, j, boxes.s1_low[~i_first], boxes.s2_high[~i_first])
    return found


def _merged_staircase(
    laws: Sequence[ArmLaw], waiting: int, until: int, wait_s: FloatArray, passed_s: FloatArray
) -> list[Handshake]:
    """Conditions "``waiting`` waits at ``wait_s`` until ``until`` reaches ``passed_s``" covering the given ones
    (arm indices from 0; positions shape (b,)), neighbours merged as :func:`delay_handshakes` says."""
    order = np.lexsort((wait_s, -passed_s))
    corners: list[tuple[float, float]] = []
    lowest = np.inf
    # Right to left, a corner is kept only if it waits lower than every corner right of it (else it is inside one).
    for k in order:
        if wait_s[k] < lowest:
            corners.append((float(wait_s[k]), float(passed_s[k])))
            lowest = wait_s[k]
    corners.reverse()

    def condition(wait: float, passed: float) -> Handshake:
        wait_t, passed_t = laws[waiting].time_at(wait), laws[until].time_at(passed)
        return Handshake(waiting + 1, until + 1, wait, passed, wait_t, passed_t, wait_t - passed_t)

    merged: list[Handshake] = []
    start = 0
    while start < len(corners):
        end, least = start, condition(*corners[start]).slack
        while end + 1 < len(corners):
            least = min(least, condition(*corners[end + 1]).slack)
            floor = max(min(least - MERGE_LOSS, AMPLE_SLACK), 0.5 * least)
            if condition(corners[start][0], corners[end + 1][1]).slack < floor:
                break
            end += 1
        merged.append(condition(corners[start][0], corners[end][1]))
        start = end + 1
    return merged


def wait_for_cycle(found: Sequence[Handshake]) -> list[int] | None:
    """Robots (numbers from 1) whose handshakes can wait on each other in a cycle, or ``None`` if none can.

    The events are "robot ``k`` reaches ``s``" and "robot ``k`` moves past ``s``",
    ordered along each robot's path (reaching ``s`` before moving past it,
    moving past ``s`` before reaching anything beyond), and each handshake
    orders its ``until`` robot reaching ``passed_s`` before its ``waiting``
    robot moving past ``wait_s``. A cell stuck with every unfinished robot
    waiting at a handshake follows these orders back from wait to wait, and
    with finitely many robots it returns to one: a cycle. So when this graph
    has none, no timing of the arms deadlocks.
    """
    from graphlib import CycleError, TopologicalSorter

    graph: dict[tuple[int, float, int], set[tuple[int, float, int]]] = {}
    for h in found:
        graph.setdefault((h.waiting, h.wait_s, 1), set()).add((h.until, h.passed_s, 0))
        graph.setdefault((h.until, h.passed_s, 0), set())
    by_robot: dict[int, list[tuple[int, float, int]]] = {}
    for event in graph:
        by_robot.setdefault(event[0], []).append(event)
    for events in by_robot.values():
        events.sort()
        for before, after in itertools.pairwise(events):
            graph[after].add(before)
    try:
        tuple(TopologicalSorter(graph).static_order())
    except CycleError as cycle:
        return sorted({event[0] for event in cycle.args[1]})
    return None
