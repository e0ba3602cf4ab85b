"""Planning a cell of N arms: each arm on its own time-optimal law, started at the times that finish soonest,
then one time law per arm.

Each arm runs its own time-optimal law from its own start time ``d_k``.
For every pair ``(i, j)`` whose chart has obstacles, robot ``j``'s start
relative to robot ``i``'s, ``d_j - d_i``, must avoid the pair's unsafe open
intervals (:func:`~coordchart.schedule.planning.baselines.unsafe_delays`, read
from the pair's chart). Choosing a side of each interval is the combinatorial
part, which arm passes first there: a mixed-integer program in the style of
Akella and Hutchinson (2002) minimizes the makespan ``max_k (d_k + T_k)``
over the start times and those sides (HiGHS, through
:func:`scipy.optimize.milp`). The schedule is then verified pair by pair on
the exact geometry, as every two-arm schedule is; a pair that keeps too
little clearance has its unsafe intervals widened and the program is solved
again. The time-domain NLP then starts from that schedule, with a time law
of its own for each arm (:func:`~coordchart.schedule.pipeline.cell_nlp.refined_plan`).
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np

from ...chart.cell import Cell
from ...chart.coordination import CoordinationChart, build_chart
from ...chart.scenario import Scenario
from ...chart.types import FloatArray
from ...errors import NoCoordinationError, PlanningError
from ..checking.acceptance import planning_standoff
from ..model.motion import IndependentMotion
from ..model.sampling import check_dt
from ..model.timelaw import ArmLaw, TimeLaw
from ..model.trajectory import sample, sample_times
from ..model.verification import Verification
from ..planning.baselines import held_law, least_slack, shared_zones, unsafe_delays
from ..planning.chart_bound import chart_lower_bound
from ..report.cell import CellPlan
from ..timing.arms import arm_bound, arm_law
from .cell_nlp import refined_plan, verified_pair
from .solve import PLANNING_COLUMNS

#: Widening (s) of a pair's unsafe intervals, each side, after its schedule kept too little clearance.
WIDENING = 1e-3
#: Least distance (s) the program keeps a relative start from an unsafe interval, well above HiGHS's
#: feasibility tolerance (1e-7).
EDGE = 1e-6
#: Time unit of the start-time programs, s: in milliseconds :data:`EDGE` is 1e-3, far above HiGHS's MIP feasibility
#: tolerance (1e-6), which it could otherwise use up on the edge and then reject its own solution.
PROGRAM_UNIT = 1e-3
#: HiGHS options tried in turn on a start-time program until one solves it (a solve error is HiGHS's, not the cell's).
#: The program is solved to optimality: HiGHS's default relative gap (1e-4) could stop 1e-4 of the makespan above
#: the least one, and a binary within its default integrality tolerance (1e-6) of a side, times the big constant,
#: could pretend to take a side it does not (the sides are rounded and fixed afterwards, at a cost).
#: HiGHS's defaults come last, should it fail on the exact program: their solution is feasible, if not the least.
_EXACT: dict[str, bool | float] = {"mip_rel_gap": 0.0, "mip_feasibility_tolerance": 1e-9}
HIGHS_OPTIONS: tuple[dict[str, bool | float], ...] = (_EXACT, {**_EXACT, "presolve": False}, {"presolve": False})
#: Programs solved at most, each after widening the pairs that failed.
ROUNDS = 6


def solve_cell(cell: Cell, dt: float = 1e-3, nlp: str = "auto") -> CellPlan:
    """Plan a cell of N arms (see the module notes).

    Parameters
    ----------
    cell : Cell
    dt : float
        Sample step of the exported trajectory, s.
    nlp : {"auto", "always", "never"}
        Whether to refine the start-time schedule by the time-domain NLP
        (:func:`~coordchart.schedule.pipeline.cell_nlp.refined_plan`). ``"auto"`` skips it where the larger
        of the chart lower bound and the slowest arm alone, on the ``dt`` grid, leaves nothing to gain.

    Raises
    ------
    NoCoordinationError
        A pair has no monotone collision-free coordination (named), or no start times keep every pair clear.
    PlanningError
        No schedule passed verification within :data:`ROUNDS`.
    """
    check_dt(dt)
    if nlp not in ("auto", "always", "never"):
        raise ValueError(f"nlp must be 'auto', 'always' or 'never', got {nlp!r}")
    charts = _charts(cell)
    laws = own_laws(cell)
    arm_bounds = [arm_bound(_alone(cell, k), 0, law) for k, law in enumerate(laws)]
    bounds = {
        (i, j): chart_lower_bound(cell.pair(i, j), chart, (arm_bounds[i], arm_bounds[j]))
        for (i, j), chart in charts.items()
    }
    unsafe = {(i, j): _merged(unsafe_delays(chart, (laws[i], laws[j]))) for (i, j), chart in charts.items()}
    durations = np.array([law.duration for law in laws])
    for _ in range(ROUNDS):
        starts = _start_times(durations, unsafe)
        if starts is None:
            pairs = ", ".join(f"robot {i + 1} and robot {j + 1}" for i, j in _blocking_pairs(durations, unsafe))
            raise NoCoordinationError(
                f"no start times keep every pair clear: the orders that {pairs} must pass in form a cycle"
            )
        motion = IndependentMotion(tuple(law.delayed(float(d)) for law, d in zip(laws, starts, strict=True)))
        trajectory, sampled = sample(cell, motion, dt)
        assert isinstance(sampled, IndependentMotion)  # a motion slowed uniformly keeps its kind
        checks = {pair: verified_pair(cell, sampled, trajectory, pair) for pair in cell.pairs()}
        failed = [pair for pair, check in checks.items() if isinstance(check, str)]
        if not failed:
            verified: dict[tuple[int, int], Verification] = {p: c for p, c in checks.items() if not isinstance(c, str)}
            plan = CellPlan(
                cell,
                sampled,
                trajectory,
                tuple(float(t) for t in durations),
                tuple(bound.duration for bound in arm_bounds),
                charts,
                bounds,
                verified,
                _with_interlock(cell, charts, laws, _baselines(durations, unsafe, starts, dt), dt),
                dt,
            )
            return plan if nlp == "never" else refined_plan(plan, always=nlp == "always")
        for pair in failed:
            if pair not in unsafe:
                raise PlanningError(f"robot {pair[0] + 1} and robot {pair[1] + 1}: {checks[pair]}")
            unsafe[pair] = _merged([(a - WIDENING, b + WIDENING) for a, b in unsafe[pair]])
    reasons = "; ".join(f"robot {i + 1} and robot {j + 1}: {checks[(i, j)]}" for i, j in failed)
    raise PlanningError(f"no cell schedule passed verification: {reasons}")


def _charts(cell: Cell) -> dict[tuple[int, int], CoordinationChart]:
    """The charts of the pairs that can collide, by arm indices (from 0); a blocked pair is named."""
    charts = {}
    for i, j in cell.pairs():
        chart = build_chart(cell.pair(i, j), columns=PLANNING_COLUMNS)
        connectivity = chart.connectivity()
        if connectivity.blocked:
            raise NoCoordinationError(f"robot {i + 1} and robot {j + 1}: {connectivity.message}")
        if not chart.is_free():
            charts[(i, j)] = chart
    return charts


def own_laws(cell: Cell) -> tuple[TimeLaw, ...]:
    """Each arm's own time-optimal law, alone on its path from t = 0 (``T_k*`` its duration)."""
    return tuple(arm_law(_alone(cell, k), 0) for k in range(cell.size))


def _alone(cell: Cell, arm: int) -> Scenario:
    """A two-arm scenario whose first robot is arm ``arm``, for the laws and bounds of that arm alone."""
    return Scenario((cell.robots[arm], cell.robots[arm]), cell.clearance, cell.obstacles, cell.name)


def _merged(intervals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Open intervals merged where they overlap or touch, sorted."""
    merged: list[tuple[float, float]] = []
    for start, end in sorted(intervals):
        if merged and start <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], end))
        else:
            merged.append((start, end))
    return merged


def _start_times(durations: FloatArray, unsafe: dict[tuple[int, int], list[tuple[float, float]]]) -> FloatArray | None:
    """Start times that minimize the makespan with every pair's relative start outside its unsafe intervals.

    Variables: the ``N`` start times, the makespan ``M`` and one binary per
    interval with two finite ends (which side the relative start takes);
    an interval open to one side forces the other; times in :data:`PROGRAM_UNIT`. ``None`` if infeasible.

    Raises
    ------
    PlanningError
        HiGHS fails on the program with every one of :data:`HIGHS_OPTIONS`.
    """
    from scipy.optimize import Bounds, LinearConstraint

    n = len(durations)
    durations = durations / PROGRAM_UNIT
    unsafe = {pair: [(a / PROGRAM_UNIT, b / PROGRAM_UNIT) for a, b in intervals] for pair, intervals in unsafe.items()}
    edge = EDGE / PROGRAM_UNIT
    finite = [(pair, a, b) for pair, intervals in unsafe.items() for a, b in intervals if np.isfinite(a + b)]
    width = n + 1 + len(finite)
    big = 4.0 * durations.sum() + max((abs(v) for _, a, b in finite for v in (a, b)), default=0.0)
    rows, upper = [], []

    def row(entries: dict[int, float], bound: float) -> None:
        line = np.zeros(width)
        for k, v in entries.items():
            line[k] += v
        rows.append(line)
        upper.append(bound)

    for k in range(n):
        row({k: 1.0, n: -1.0}, -durations[k])  # d_k + T_k <= M
    # Each side is kept EDGE clear of its interval: the solver's feasibility tolerance then cannot put a relative
    # start inside one.
    for (i, j), intervals in unsafe.items():
        for a, b in intervals:
            if not np.isfinite(a) and np.isfinite(b):
                row({i: 1.0, j: -1.0}, -b - edge)  # d_j - d_i >= b
            elif np.isfinite(a) and not np.isfinite(b):
                row({j: 1.0, i: -1.0}, a - edge)  # d_j - d_i <= a
            elif not np.isfinite(a) and not np.isfinite(b):
                return None
    for y, ((i, j), a, b) in enumerate(finite, start=n + 1):
        row({j: 1.0, i: -1.0, y: -big}, a - edge)  # side 0: d_j - d_i <= a
        row({i: 1.0, j: -1.0, y: big}, big - b - edge)  # side 1: d_j - d_i >= b
    cost = np.zeros(width)
    cost[n] = 1.0
    integrality = np.concatenate([np.zeros(n + 1), np.ones(len(finite))])
    lower = np.zeros(width)
    high = np.concatenate([np.full(n + 1, np.inf), np.ones(len(finite))])
    constraints = LinearConstraint(np.array(rows), -np.inf, np.array(upper))
    found = _highs(cost, constraints, integrality, Bounds(lower, high))
    if found is None:
        return None
    # The sides, rounded, fixed for a last solve: a binary within the solver's integrality tolerance of 0 or 1,
    # times the big constant, would let a relative start into its interval.
    sides = np.round(found[n + 1 :])
    fixed_low, fixed_high = np.concatenate([lower[: n + 1], sides]), np.concatenate([high[: n + 1], sides])
    found = _highs(cost, constraints, np.zeros(width), Bounds(fixed_low, fixed_high))
    if found is None:
        return None
    starts = np.maximum(found[:n], 0.0) * PROGRAM_UNIT
    return starts - starts.min()


def _highs(cost: FloatArray, constraints, integrality: FloatArray, bounds) -> FloatArray | None:
    """The solution of a (mixed-integer) linear program by HiGHS, or ``None`` if it is infeasible.

    Raises
    ------
    PlanningError
        HiGHS fails on it with every one of :data:`HIGHS_OPTIONS`.
    """
    from scipy.optimize import milp

    for options in HIGHS_OPTIONS:
        with warnings.catch_warnings():
            # scipy names the HiGHS options it does not wrap itself, and passes them on.
            warnings.filterwarnings("ignore", "Unrecognized options", RuntimeWarning)
            result = milp(cost, constraints=constraints, integrality=integrality, bounds=bounds, options=options)
        if result.status == 0 and result.x is not None:
            return result.x
        if result.status == 2:
            return None
    raise PlanningError(f"HiGHS could not solve the start-time program: {result.message}")


def _blocking_pairs(
    durations: FloatArray, unsafe: dict[tuple[int, int], list[tuple[float, float]]]
) -> list[tuple[int, int]]:
    """A least set of pairs whose unsafe intervals alone leave no start times (each one dropped in turn, kept
    only if the rest then have start times): the cycle to name."""
    kept = dict(unsafe)
    for pair in list(unsafe):
        rest = {p: v for p, v in kept.items() if p != pair}
        if _start_times(durations, rest) is None:
            kept = rest
    return sorted(kept)


#: Cells of up to this many arms try every order of their arms for the sequential and minimum-delay baselines.
BASELINE_ORDERS = 7


def _baselines(
    durations: FloatArray, unsafe: dict[tuple[int, int], list[tuple[float, float]]], starts: FloatArray, dt: float
) -> dict[str, tuple[float | None, tuple[int, ...]]]:
    """Sequential and minimum delay in their best orders (each arm on its own law), by the same unsafe sets, as
    exported at ``dt`` (their makespans stretched onto the grid, as the schedule's is).

    Minimum delay starts each arm of an order at the least time at or after the
    one before it that keeps it clear of every arm started before. Every order is tried up to
    :data:`BASELINE_ORDERS` arms; in larger cells the robots' own order, the longest arm first, and the order of
    the schedule's start times (``starts``, s).
    """
    n = len(durations)
    if n <= BASELINE_ORDERS:
        orders = list(itertools.permutations(range(n)))
    else:
        candidates = [
            tuple(range(n)),
            tuple(np.argsort(-durations, kind="stable")),
            tuple(np.argsort(starts, kind="stable")),
        ]
        orders = list(dict.fromkeys(tuple(int(k) for k in order) for order in candidates))
    best: dict[str, tuple[float | None, tuple[int, ...]]] = {"sequential": (None, ()), "min_delay": (None, ())}
    for order in orders:
        for name, finish in (("sequential", _sequential_finish), ("min_delay", _min_delay_finish)):
            value, incumbent = finish(order, durations, unsafe), best[name][0]
            if value is not None and (incumbent is None or value < incumbent):
                best[name] = (value, tuple(k + 1 for k in order))
    return {name: (None if value is None else _on_grid(value, dt), order) for name, (value, order) in best.items()}


def _on_grid(duration: float, dt: float) -> float:
    """A planned duration as exported (:func:`~coordchart.schedule.model.trajectory.sample_times`), s."""
    return float(sample_times(duration, dt)[-1])


def _relative_ok(unsafe, i: int, j: int, di: float, dj: float) -> bool:
    """Whether arms ``i`` and ``j`` started at ``di`` and ``dj`` avoid the pair's unsafe intervals."""
    if (i, j) in unsafe:
        delta, intervals = dj - di, unsafe[(i, j)]
    elif (j, i) in unsafe:
        delta, intervals = di - dj, unsafe[(j, i)]
    else:
        return True
    return all(not (a < delta < b) for a, b in intervals)


def _sequential_finish(order, durations, unsafe) -> float | None:
    """Each arm starts once the one before it has finished; its makespan, if every pair is clear."""
    starts = np.concatenate([[0.0], np.cumsum(durations[list(order)])[:-1]])
    start_of = dict(zip(order, starts, strict=True))
    clear = all(_relative_ok(unsafe, i, j, start_of[i], start_of[j]) for i, j in itertools.combinations(order, 2))
    return float((starts + durations[list(order)]).max()) if clear else None


def _min_delay_finish(order, durations, unsafe) -> float | None:
    """Each arm starts at the least time, at or after the one before it, clear of every arm already started."""
    start_of: dict[int, float] = {}
    earliest = 0.0
    for arm in order:
        candidates = sorted({earliest, *(_edges(unsafe, arm, start_of))})
        chosen = next(
            (
                t
                for t in candidates
                if t >= earliest and all(_relative_ok(unsafe, other, arm, d, t) for other, d in start_of.items())
            ),
            None,
        )
        if chosen is None:
            return None
        start_of[arm] = earliest = chosen
    return max(start_of[k] + durations[k] for k in order)


def _edges(unsafe, arm: int, start_of: dict[int, float]) -> list[float]:
    """The start times of ``arm`` at which an unsafe interval with an arm already started ends."""
    edges = []
    for other, d in start_of.items():
        if (other, arm) in unsafe:
            edges += [d + b for _, b in unsafe[(other, arm)] if np.isfinite(b)]
        if (arm, other) in unsafe:
            edges += [d - a for a, _ in unsafe[(arm, other)] if np.isfinite(a)]
    return edges


#: Cells of up to this many arms try every ranking of their arms for the interlock.
INTERLOCK_RANKINGS = 4


def _with_interlock(
    cell: Cell,
    charts: dict[tuple[int, int], CoordinationChart],
    laws: tuple[ArmLaw, ...],
    baselines: dict[str, tuple[float | None, tuple[int, ...]]],
    dt: float,
) -> dict[str, tuple[float | None, tuple[int, ...]]]:
    """``baselines`` with the interlock of industrial practice in its best ranking of the arms: every ranking
    up to :data:`INTERLOCK_RANKINGS` arms, else the best minimum-delay order and the robots' own order.

    A ranking whose interlock leaves a pair short of clearance on the exact geometry does not count (a zone that
    reaches an arm's goal keeps that arm in it for good: practice cannot rank it first).
    """
    if cell.size <= INTERLOCK_RANKINGS:
        rankings = list(itertools.permutations(range(cell.size)))
    else:
        rankings = [tuple(k - 1 for k in baselines["min_delay"][1]), tuple(range(cell.size))]
    pieces: dict[int, dict[float, tuple[TimeLaw, TimeLaw]]] = {}
    best: tuple[float | None, tuple[int, ...]] = (None, ())
    for ranks in dict.fromkeys(r for r in rankings if r):
        motion = interlock_motion(cell, charts, laws, ranks, pieces)
        if best[0] is not None and motion.duration >= best[0]:
            continue
        clear = all(
            least_slack(cell.pair(i, j), motion.pair(i, j)) >= planning_standoff(cell.pair(i, j)) for i, j in charts
        )
        if clear:
            best = (motion.duration, tuple(k + 1 for k in ranks))
    value = None if best[0] is None else _on_grid(best[0], dt)
    return {**baselines, "interlock": (value, best[1])}


def interlock_motion(
    cell: Cell,
    charts: dict[tuple[int, int], CoordinationChart],
    laws: tuple[ArmLaw, ...],
    ranks: tuple[int, ...],
    pieces: dict[int, dict[float, tuple[TimeLaw, TimeLaw]]] | None = None,
) -> IndependentMotion:
    """Each arm waits at the first edge of its interlock zones with the arms ranked before it (``ranks``,
    indices from 0, first to last) until every one of them has left its own zone with it.

    The zones of a pair are :func:`~coordchart.schedule.planning.baselines.shared_zones`, the projections of its
    chart obstacles; an arm ranked first never waits. ``pieces`` keeps the laws to and from each wait point
    (by arm, then position) for the next ranking.
    """
    pieces = {} if pieces is None else pieces
    motions: dict[int, ArmLaw] = {}
    for place, arm in enumerate(ranks):
        waits = []
        for other in ranks[:place]:
            pair = (min(arm, other), max(arm, other))
            zones = shared_zones(charts[pair]) if pair in charts else None
            if zones is not None:
                mine, theirs = (zones[0], zones[1]) if arm < other else (zones[1], zones[0])
                waits.append((mine[0], motions[other].time_at(theirs[1])))
        motions[arm] = _waiting_law(cell, arm, laws[arm], waits, pieces)
    return IndependentMotion(tuple(motions[k] for k in range(cell.size)))


def _waiting_law(
    cell: Cell,
    arm: int,
    own: ArmLaw,
    waits: list[tuple[float, float]],
    pieces: dict[int, dict[float, tuple[TimeLaw, TimeLaw]]],
) -> ArmLaw:
    """The arm's own law, or, if it would enter the first of its zones ``(entry, until)`` too early, held there
    until the last ``until`` (s) (:func:`~coordchart.schedule.planning.baselines.held_law`)."""
    if not waits:
        return own
    entry = min(edge for edge, _ in waits)
    until = max(time for _, time in waits)
    return held_law(_alone(cell, arm), 0, own, entry, until, pieces.setdefault(arm, {}))
