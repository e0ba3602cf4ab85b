"""The jerk-limited schedule: smooth the chosen curve, cut it at its rests, time each segment, verify.

Where a designated path turns a sharp corner the tangent jumps, and where a
blend meets a segment the curvature jumps: a bounded-jerk motion passes
either only at rest with zero acceleration, so the smoothed curve is cut
there into segments timed each from rest to rest. The result is verified like
any schedule, and its exact joint jerk and the third differences of its
samples against the jerk limit (:func:`~coordchart.schedule.checking.verify.jerk_ratio`).
A motion that exceeds a limit between the checked points is slowed uniformly
by the measured ratio; a smoothed curve that loses the clearance is built again
with a smaller ``W`` (:data:`SMOOTHING_WIDTHS`), and then from the next fastest
verified schedule.

No library does this: toppra bounds velocity and acceleration only
(hungpham2511/toppra#133), ruckig times point-to-point motions in joint
space, not a given path.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np

from ....chart.coordination import CoordinationChart
from ....chart.scenario import Scenario
from ....chart.types import FloatArray
from ....errors import PlanningError
from ...checking.verify import MOTION_CHECK_RATE, MOTION_CHECK_SAMPLES, jerk_ratio
from ...io.forked import run_beside
from ...model.candidate import Candidate
from ...model.motion import IndependentMotion, Motion
from ...model.provenance import Provenance
from ..baselines import BASELINES
from .arms import ArmJerkLaw, JerkProfiles, OwnJerkLawsMotion, PendingJerkProfiles
from .curve import RetimedMotion, SmoothCurve
from .segment import Limits, SegmentNlp, jerk_limits, scenario_limits

#: The jerk-limited baselines: these rules of :data:`~coordchart.schedule.planning.baselines.BASELINES` with each
#: arm on its own jerk-limited optimal law.
JERK_BASELINES = (
    "min_delay_robot1_first",
    "min_delay_robot2_first",
    "sequential_robot1_first",
    "sequential_robot2_first",
)
#: A motion whose exact joint rates, jerk included, can be taken (:meth:`joint_rates`) and that can be slowed.
JerkMotion = RetimedMotion | OwnJerkLawsMotion

#: Knot spacings ``W`` of the smoothed curve tried, s of the chosen law's time, widest (smoothest) first.
SMOOTHING_WIDTHS = (0.02, 0.01, 0.005)


def rest_points(scenario: Scenario, curve: SmoothCurve) -> FloatArray:
    """``u`` of the segment ends: 0, each place an arm reaches a piece joint of its path, and the end."""
    found = [0.0, curve.end]
    for i, robot in enumerate(scenario.robots):
        found.extend(curve.first_reach(i, float(c)) for c in robot.path.joints)
    points: FloatArray = np.unique(np.clip(found, 0.0, curve.end))
    return points[np.concatenate([[True], np.diff(points) > 1e-9])]


@dataclass(frozen=True)
class JerkPlan:
    """A verified jerk-limited schedule and what it cost.

    Parameters
    ----------
    candidate : Candidate
        The jerk-limited schedule, verified and sampled.
    unlimited : Candidate
        The fastest schedule without a jerk limit, against which the cost is reported.
    limits : ndarray, shape (4,)
        Jerk limits of the four joints, rad/s^3.
    source : str
        Where the limits come from (``"scenario"``, or the default's rule).
    width : float or None
        Knot spacing of the smoothed curve, s (``None`` for a jerk-limited baseline: no curve is smoothed).
    deviation : float or None
        Largest distance in the chart (units of s) between the smoothed curve and the chosen schedule at the same
        time (``None`` for a baseline).
    rests : int
        Inner rests (path joints passed at rest).
    jerk_ratio : float
        Largest third difference of the exported positions over its limit (:func:`~.verify.jerk_ratio`).
    motion_ratios : tuple of float
        Largest velocity, acceleration and jerk over their limits on the continuous motion, densely.
    solver : list of dict
        IPOPT figures per segment.
    robot_durations : tuple of float
        ``(T1^J, T2^J)``: each arm alone on its own jerk-limited time-optimal law, s (:mod:`.arms`).
    robot_refinements : tuple of float
        The share of each of them its last refinement moved it by (:attr:`.arms.ArmJerkLaw.refinement`).
    baselines : dict
        Each jerk-limited baseline's verified duration (s), or ``None`` where it gives no verified schedule.
    """

    candidate: Candidate
    unlimited: Candidate
    limits: FloatArray
    source: str
    width: float | None
    deviation: float | None
    rests: int
    jerk_ratio: float
    motion_ratios: tuple[float, float, float]
    solver: list[dict]
    robot_durations: tuple[float, float] = (np.nan, np.nan)
    robot_refinements: tuple[float, float] = (np.nan, np.nan)
    baselines: dict[str, float | None] = field(default_factory=dict)

    @property
    def extra_time(self) -> float:
        """What the jerk limit costs: the jerk-limited duration minus the unlimited one, s."""
        return self.candidate.duration - self.unlimited.duration

    def as_dict(self) -> dict:
        """The ``summary.json`` ``jerk`` block (durations rounded to 1e-9 s)."""
        return {
            "limit": {"robot1": self.limits[:2].tolist(), "robot2": self.limits[2:].tolist()},
            "source": self.source,
            "duration": round(self.candidate.duration, 9),
            "unlimited_duration": round(self.unlimited.duration, 9),
            "extra_time": round(self.extra_time, 9),
            "robot_optimal_durations": [round(t, 9) for t in self.robot_durations],
            "robot_optimal_refinement": list(self.robot_refinements),
            "baselines": {name: None if t is None else round(t, 9) for name, t in self.baselines.items()},
            "method": self.candidate.method,
            "provenance": self.candidate.provenance.as_list(),
            "third_difference_ratio": self.jerk_ratio,
            "motion_ratios": {
                "velocity": self.motion_ratios[0],
                "acceleration": self.motion_ratios[1],
                "jerk": self.motion_ratios[2],
            },
            "min_clearance": self.candidate.verification.min_clearance,
            "smoothing_width": self.width,
            "curve_deviation": self.deviation,
            "rests": self.rests,
            "nlp": self.solver,
        }


def jerk_limited(
    scenario: Scenario,
    chart: CoordinationChart,
    candidates: tuple[Candidate, ...],
    dt: float,
    own: PendingJerkProfiles,
) -> JerkPlan:
    """The fastest verified jerk-limited schedule: a re-timed plan (see the module notes) or a jerk-limited baseline.

    The schedules are tried fastest first, each smoothed with the widths of
    :data:`SMOOTHING_WIDTHS` in turn; a smoothed curve that comes closer than
    the kept standoff beyond the clearance is not timed (a schedule that grazes a
    chart obstacle, as a minimum delay does, loses its clearance when its
    corner is rounded). The jerk-limited baselines (:data:`JERK_BASELINES`:
    each arm on its own jerk-limited optimal law, :mod:`.arms`) are verified
    the same way, and the faster of the two is returned, so it is never slower
    than a verified jerk-limited baseline. The cost is reported against the
    fastest schedule without a jerk limit. ``own``: the arms' own laws, started
    beside the plan (:class:`~.arms.PendingJerkProfiles`; its owner ends them).

    Raises
    ------
    PlanningError
        No jerk-limited schedule passed verification.
    """
    limits = scenario_limits(scenario)

    def own_and_baselines() -> tuple[JerkProfiles, dict[str, JerkPlan | None]]:
        laws = own.result()
        return laws, _jerk_baselines(scenario, chart, laws, limits, dt)

    # The smoothed plan needs neither the arms' own laws nor the baselines: it is made beside them.
    (smoothed, reasons), (laws, baselines) = run_beside(
        partial(_smoothed, scenario, candidates, limits, dt), "the smoothed plan", own_and_baselines
    )
    plans = [plan for plan in (smoothed, *baselines.values()) if plan is not None]
    if not plans:
        raise PlanningError("no jerk-limited schedule passed verification: " + "; ".join(reasons))
    fastest = min(plans, key=lambda plan: (plan.candidate.duration, plan.candidate.planned_duration))
    durations = {name: None if plan is None else plan.candidate.duration for name, plan in baselines.items()}
    return replace(
        fastest,
        unlimited=candidates[0],
        robot_durations=laws.durations,
        robot_refinements=laws.refinements,
        baselines=durations,
    )


def _smoothed(
    scenario: Scenario, candidates: tuple[Candidate, ...], limits: Limits, dt: float
) -> tuple[JerkPlan | None, list[str]]:
    """The first verified schedule re-timed along its smoothed curve, fastest first (``None`` if none), and why
    the others failed."""
    from ...checking.acceptance import kept_standoff

    kept = kept_standoff(scenario)
    reasons: list[str] = []
    for unlimited in candidates:
        for width in SMOOTHING_WIDTHS:
            curve = SmoothCurve.of(unlimited.motion, width)
            slack = _curve_clearance(scenario, curve) - scenario.clearance
            if slack < kept:
                reasons.append(f"{unlimited.name} smoothed over {1000 * width:g} ms keeps only {slack:.3g}")
                continue
            plan = _plan(scenario, unlimited, curve, limits, dt)
            if isinstance(plan, str):
                reasons.append(f"{unlimited.name} smoothed over {1000 * width:g} ms: {plan}")
                continue
            return plan, reasons
    return None, reasons


def _jerk_baselines(
    scenario: Scenario, chart: CoordinationChart, own: JerkProfiles, limits: Limits, dt: float
) -> dict[str, JerkPlan | None]:
    """Each of :data:`JERK_BASELINES` with both arms on their own jerk-limited laws, verified (``None`` where the
    rule gives no collision-free schedule or it fails verification)."""
    plans: dict[str, JerkPlan | None] = {}
    for name in JERK_BASELINES:
        motion = BASELINES[name](scenario, chart, own)  # type: ignore[arg-type]
        plans[name] = None
        if motion is None:
            continue
        assert isinstance(motion, IndependentMotion)
        laws: tuple[ArmJerkLaw, ArmJerkLaw] = motion.laws  # type: ignore[assignment]
        timed, ratios = _within_limits(scenario, OwnJerkLawsMotion(laws), limits)
        made = Provenance.start(name).then("jerk-limited", laws="each arm's own")
        verified = _verified(scenario, made, timed, dt, limits)
        if isinstance(verified, str):
            continue
        candidate, third = verified
        rests = sum(len(robot.path.joints) for robot in scenario.robots)
        plans[name] = JerkPlan(
            candidate, candidate, limits.jerk, jerk_limits(scenario)[1], None, None, rests, third, ratios, []
        )
    return plans


def _plan(scenario: Scenario, unlimited: Candidate, curve: SmoothCurve, limits: Limits, dt: float) -> JerkPlan | str:
    """Time a smoothed curve segment by segment and verify it; the plan, or why it failed."""
    rests = rest_points(scenario, curve)
    law, solver = None, []
    for start, stop in itertools.pairwise(rests):
        piece, figures = SegmentNlp.along(scenario, curve, float(start), float(stop), limits).solve()
        law = piece if law is None else law.then(piece)
        solver.append(figures)
    assert law is not None
    motion, ratios = _within_limits(scenario, RetimedMotion(curve, law), limits)
    verified = _verified(scenario, unlimited.provenance.then("jerk-limited"), motion, dt, limits)
    if isinstance(verified, str):
        return verified
    candidate, third = verified
    return JerkPlan(
        candidate,
        unlimited,
        limits.jerk,
        jerk_limits(scenario)[1],
        curve.width,
        _deviation(unlimited.motion, curve),
        len(rests) - 2,
        third,
        ratios,
        solver,
    )


def _curve_clearance(scenario: Scenario, curve: SmoothCurve) -> float:
    """Least link-surface gap along the smoothed curve, sampled every 0.1 ms of ``u`` (the timing cannot change it)."""
    from ...checking.verify import link_surface_distance

    u = np.linspace(0.0, curve.end, max(int(curve.end / 1e-4), 2) + 1)
    s = curve.positions(u)
    q = np.hstack([robot.positions(s[:, i]) for i, robot in enumerate(scenario.robots)])
    return float(link_surface_distance(scenario, q).min())


def _within_limits(
    scenario: Scenario, motion: JerkMotion, limits: Limits
) -> tuple[JerkMotion, tuple[float, float, float]]:
    """Slow the motion uniformly by :meth:`~.segment.Limits.slowdown` of its exact rates at dense samples (its
    margin covers the peaks between them, which the verification's own samples may hit)."""
    count = min(max(int(motion.duration * MOTION_CHECK_RATE), 2), MOTION_CHECK_SAMPLES)
    times = np.linspace(0.0, motion.duration, count + 1)
    ratios = limits.ratios(*motion.joint_rates(scenario, times))
    factor = limits.slowdown(ratios)
    if factor > 1.0:
        motion = motion.scaled(factor * (1.0 + 1e-9))
        ratios = limits.ratios(*motion.joint_rates(scenario, times * factor * (1.0 + 1e-9)))
    return motion, ratios


def _verified(
    scenario: Scenario, made: Provenance, motion: Motion, dt: float, limits: Limits
) -> tuple[Candidate, float] | str:
    """The sampled, verified candidate (made as ``made``) and its third-difference jerk ratio, or why it failed."""
    from ...checking.acceptance import realize, short_of_standoff

    candidate = realize(scenario, made, motion, dt)
    if isinstance(candidate, str):
        return candidate
    shortfall = short_of_standoff(scenario, candidate.verification)
    if shortfall is not None:
        return shortfall
    third = jerk_ratio(candidate.trajectory, limits.jerk)
    if third > 1.0:
        return f"a third difference of the exported positions reaches {third:.9f} of the jerk limit"
    return candidate, third


def _deviation(motion: Motion, curve: SmoothCurve) -> float:
    """Largest chart distance between the smoothed curve at ``u`` and the schedule at ``u - 2 W``."""
    u = np.linspace(0.0, curve.end, 4001)
    original = motion.progress(np.clip(u - 2.0 * curve.width, 0.0, motion.duration))[0]
    return float(np.max(np.hypot(*(curve.positions(u) - original).T)))
