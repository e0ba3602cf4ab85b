"""A cell's schedule refined by the time-domain NLP: one time law per arm, verified pair by pair.

The start-time schedule keeps every arm on its own time-optimal law, so an
arm that must let another pass waits at its start. The time-domain NLP
(:class:`~coordchart.schedule.planning.nlp.time_domain.TimeDomainNlp`, with
a chart-distance row for every pair whose chart has obstacles) starts from it
and lets each arm slow, wait or hurry anywhere along its path. As for two
arms, each solution is then timed exactly along the N-dimensional curve it
traces (:func:`~coordchart.schedule.timing.arms.time_curve`), sampled, and
verified pair by pair on the exact geometry; it replaces the start-time
schedule only if it is faster on the ``dt`` grid and its handshakes
(:attr:`~coordchart.schedule.report.cell.CellPlan.handshakes`) cannot deadlock.
"""

from __future__ import annotations

from dataclasses import replace

from ...chart.cell import Cell
from ...errors import PlanningError
from ..checking.acceptance import short_of_standoff
from ..checking.verify import verify_motion, verify_trajectory
from ..model.curves import settled
from ..model.motion import CurveMotion, IndependentMotion, Motion
from ..model.trajectory import Trajectory, sample, sample_times
from ..model.verification import Verification
from ..report.cell import CellPlan
from ..timing.arms import time_curve

#: Chart offsets (units of s) of the cell's time-domain NLP, each solved from the start-time schedule until one
#: verifies: the boldest of the two-arm chain's, then its widest start.
CELL_OFFSETS = (0.00025, 0.002)


def refined_plan(plan: CellPlan, always: bool = False) -> CellPlan:
    """``plan`` (a start-time schedule) or, if faster on its ``dt`` grid, the fastest verified schedule of the
    time-domain NLP from it (see the module notes).

    Unless ``always``, the NLP runs only where it can gain: when the larger of
    the chart lower bound and the slowest arm alone (``max T_k*``, its own
    time-optimal law), on the grid, lies below the plan's duration. It is
    solved at each of :data:`CELL_OFFSETS` in turn until a schedule verifies.
    """
    from ..planning.nlp.common import chart_distance
    from ..planning.nlp.time_domain import TimeDomainNlp

    floor = max(plan.chart_lower_bound, plan.arms_alone_bound)
    if not plan.charts or (not always and float(sample_times(floor, plan.dt)[-1]) >= plan.duration):
        return plan
    cell = plan.cell
    nlp = TimeDomainNlp(cell.robots, {pair: chart_distance(chart) for pair, chart in sorted(plan.charts.items())})
    for offset in CELL_OFFSETS:
        solution = nlp.solve(plan.motion, (offset,))[0]
        if solution.curve is None:
            continue
        try:
            motion = time_curve(cell, settled(solution.curve))
        except PlanningError:  # no time law along the NLP's curve: the start times stand
            continue
        trajectory, sampled = sample(cell, motion, plan.dt)
        if trajectory.duration >= plan.duration:
            continue
        assert isinstance(sampled, CurveMotion)  # a motion slowed uniformly keeps its kind
        checks = {pair: verified_pair(cell, sampled, trajectory, pair) for pair in cell.pairs()}
        verified = {pair: check for pair, check in checks.items() if not isinstance(check, str)}
        if len(verified) < len(checks):
            continue
        made = plan.provenance.then("time-domain NLP", chart_offset=offset)
        refined = replace(plan, motion=sampled, trajectory=trajectory, verification=verified, provenance=made)
        try:
            refined.handshakes  # noqa: B018 (kept on the plan: a wait-for cycle refuses it)
        except PlanningError:
            continue
        return refined
    return plan


def verified_pair(
    cell: Cell, motion: IndependentMotion | CurveMotion, trajectory: Trajectory, pair: tuple[int, int]
) -> Verification | str:
    """A pair's planned motion and samples verified on the exact geometry, or why they fail."""
    i, j = pair
    scenario = cell.pair(i, j)
    columns = [2 * i, 2 * i + 1, 2 * j, 2 * j + 1]
    projected = Trajectory(
        trajectory.t,
        trajectory.s[:, [i, j]],
        trajectory.q[:, columns],
        trajectory.qd[:, columns],
        trajectory.qdd[:, columns],
    )
    pair_motion: Motion = motion.pair(i, j)
    verification = verify_motion(scenario, pair_motion).joined(verify_trajectory(scenario, projected))
    if not verification.passed:
        return "; ".join(verification.failures)
    return short_of_standoff(scenario, verification) or verification
