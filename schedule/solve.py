"""The planning pipeline: chart, baselines, route search, NLP, time laws, verification.

``result = schedule.solve(scenario)`` returns the fastest schedule that passed
independent verification, among the NLP results, the searched routes and
the baselines, so it is never slower than a verified baseline.

Every schedule is planned and verified as a continuous motion and only
then sampled at ``dt``: the plan is the same at every sample rate, and the
exported trajectory is the plan stretched by less than one step.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import TYPE_CHECKING

import numpy as np
from coordchart.chart.coordination import CoordinationChart, build_chart
from coordchart.chart.errors import NoCoordinationError, PlanningError, ScenarioError
from coordchart.chart.scenario import Scenario, load_scenario
from coordchart.schedule import baselines
from coordchart.schedule.bounds import chart_lower_bound
from coordchart.schedule.motion import Motion, QuadraticCurve, sample, settled, time_curve
from coordchart.schedule.result import Candidate, Result
from coordchart.schedule.search import Route, find_routes
from coordchart.schedule.verify import Verification, verify_motion, verify_trajectory

if TYPE_CHECKING:
    import casadi as ca
    from coordchart.schedule.jerk import JerkPlan
    from coordchart.schedule.nlp import ArmTimeLaws, NlpSolution

#: Chart-distance margins (units of s) the NLP keeps, shrinking while its schedules verify; each
#: solve starts from the fastest verified schedule so far.
NLP_MARGINS = (0.002, 0.001, 0.0005)
#: Chart-distance margins (units of s) of the time-domain NLP, solved in turn, each from the last.
TIME_DOMAIN_MARGINS = (0.002, 0.001, 0.0005, 0.00025)
#: Bisection steps between the last verified and the first unverified time-domain curve.
BLEND_STEPS = 5
#: Wider margins tried only when none of :data:`NLP_MARGINS` gave a verified schedule.
NLP_WIDER_MARGINS = (0.006, 0.015)
#: Chart columns used for planning: the search, the NLP and the screens work at this resolution or
#: coarser, and every schedule is checked on the exact geometry, so ``chart.json``'s 401 are not needed.
PLANNING_COLUMNS = 201
#: With ``nlp="auto"`` the NLP runs only if the fastest verified schedule is more than this share above
#: the chart lower bound (nothing can be gained below it).
NLP_WORTHWHILE = 0.02
#: Routes whose estimated cost is within this factor of the cheapest get an NLP solve.
PROMISING = 1.25
#: Share of the planning margin (:func:`~coordchart.schedule.baselines.plan_margin`) a returned schedule keeps as its
#: least link gap beyond the clearance: the baselines plan with the full margin at sampled times.
KEPT_SHARE = 0.5
#: Sample steps of the exported trajectory allowed, s.
DT_RANGE = (1e-4, 0.05)
#: Most rows an exported trajectory may have.
MAX_ROWS = 2_000_000


@dataclass
class _Stages:
    """Wall time per pipeline stage, s."""

    seconds: dict[str, float] = field(default_factory=dict)

    def timed(self, stage: str, work: Callable):
        started = time.perf_counter()
        try:
            return work()
        finally:
            self.seconds[stage] = self.seconds.get(stage, 0.0) + time.perf_counter() - started


@dataclass
class CandidatePool:
    """Every schedule tried: the verified ones and why the others were not.

    Parameters
    ----------
    scenario : Scenario
    dt : float
        Sample step of the exported trajectories, s.
    stages : _Stages
        Where verification time is booked.
    """

    scenario: Scenario
    dt: float
    stages: _Stages
    accepted: list[Candidate] = field(default_factory=list)
    rejected: dict[str, str] = field(default_factory=dict)

    def consider(
        self, name: str, motion: Motion | None, reason: str = "the rule gives no collision-free schedule"
    ) -> bool:
        """Verify a motion and keep it if it passes; ``None`` records ``reason``. Whether it verified."""
        if motion is None:
            self.rejected[name] = reason
            return False
        if motion.duration / self.dt > MAX_ROWS:
            raise ScenarioError(
                f"the motion takes {motion.duration:.6g} s, so --dt {self.dt:g} would export more than {MAX_ROWS} "
                "rows: choose a larger --dt"
            )
        candidate = self.stages.timed("verification", lambda: realize(self.scenario, name, motion, self.dt))
        if isinstance(candidate, str):
            self.rejected[name] = candidate
            return False
        shortfall = short_of_margin(self.scenario, candidate.verification)
        if shortfall is not None:
            self.rejected[name] = shortfall
            return False
        self.accepted.append(candidate)
        return True

    @property
    def best(self) -> Candidate | None:
        """The fastest verified candidate, by its planned duration.

        Exported durations are the planned ones rounded up to whole steps, so
        the choice is the same at every ``dt`` (ties at a coarse step do not
        flip it) and the fastest plan is also the fastest export.
        """
        return min(self.accepted, key=lambda c: c.planned_duration, default=None)


def solve(
    scenario: Scenario | str,
    dt: float = 1e-3,
    columns: int = PLANNING_COLUMNS,
    nlp: str = "auto",
    smooth: bool = False,
    handshake_plan: bool = False,
) -> Result:
    """Plan the minimum-time collision-free coordination of a scenario.

    Parameters
    ----------
    scenario : Scenario or path
        A scenario, or the path of its TOML file.
    dt : float
        Sample step of the exported trajectory, s, within :data:`DT_RANGE`.
    columns : int
        Chart columns in s1 (the chart is kept in the result).
    nlp : {"auto", "always", "never"}
        Whether to run the NLP. ``"auto"`` skips it when a verified schedule is
        already within :data:`NLP_WORTHWHILE` of the chart lower bound, since no
        schedule can gain more than that.
    smooth : bool
        Also make the jerk-limited schedule (:mod:`coordchart.schedule.jerk`) when the
        scenario has no ``jerk_limit`` (with one it is always made, and returned).
    handshake_plan : bool
        Return the fastest schedule as run with its handshakes on time
        (:func:`~coordchart.schedule.execution.handshake_plan`): safe whatever the
        timing, and it never waits for a handshake on time. Not with ``smooth``
        or a ``jerk_limit`` (its braking is acceleration-limited only).

    Returns
    -------
    Result

    Raises
    ------
    ScenarioError
        The scenario is invalid, or ``dt`` is out of range.
    NoCoordinationError
        No monotone collision-free coordination exists.
    PlanningError
        No candidate passed verification.
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    check_dt(dt)
    if nlp not in ("auto", "always", "never"):
        raise ValueError(f"nlp must be 'auto', 'always' or 'never', got {nlp!r}")
    if handshake_plan and (smooth or has_jerk_limit(scenario)):
        raise ScenarioError(
            "--handshake-plan cannot be combined with --smooth or a jerk_limit: its braking for the handshakes "
            "keeps the acceleration limits only"
        )
    _check_end_slack(scenario)
    stages = _Stages()
    chart = stages.timed("chart", lambda: build_chart(scenario, columns=columns))
    connectivity = stages.timed("chart", chart.connectivity)
    if connectivity.blocked:
        raise NoCoordinationError(connectivity.message)
    profiles = stages.timed("time laws", lambda: baselines.arm_profiles(scenario))
    chart_bound = stages.timed("search", lambda: chart_lower_bound(scenario, chart, profiles.bounds))
    pool = CandidatePool(scenario, dt, stages)
    for name, rule in baselines.BASELINES.items():
        pool.consider(name, _attempt(stages, "baselines", partial(rule, scenario, chart, profiles)))
    routes = stages.timed("search", lambda: find_routes(scenario, chart, profiles.durations))
    route_motions = {}
    for route in routes:
        motion = _attempt(stages, "time laws", partial(time_curve, scenario, route.curve))
        route_motions[route.label] = motion
        pool.consider(f"search {route.label}", motion, "no time law on the route's curve")
    fastest = pool.best.planned_duration if pool.best else np.inf
    worthwhile = nlp == "always" or (nlp == "auto" and fastest > (1.0 + NLP_WORTHWHILE) * chart_bound)
    solutions: list[NlpSolution | ArmTimeLaws] = []
    if worthwhile and (routes or pool.best is not None):
        from coordchart.schedule.nlp import chart_distance  # CasADi costs start-up; most cells never need the NLP

        distance = stages.timed("nlp", lambda: chart_distance(chart))
        solutions.extend(_run_nlp(scenario, chart, stages, pool, routes, route_motions, distance))
        if pool.best is not None:
            solutions.extend(_run_time_domain_nlp(scenario, chart, stages, pool, distance))
    best = pool.best
    if best is None:
        raise PlanningError(
            "no candidate schedule passed verification: " + "; ".join(f"{k}: {v}" for k, v in pool.rejected.items())
        )
    accepted = tuple(sorted(pool.accepted, key=lambda c: c.planned_duration))
    jerk = _jerk_limited(scenario, accepted, dt, stages) if smooth or has_jerk_limit(scenario) else None
    if handshake_plan:
        best = stages.timed("handshakes", partial(_handshake_plan, scenario, chart, best, dt))
    return Result(
        scenario=scenario,
        chart=chart,
        best=jerk.candidate if jerk is not None and has_jerk_limit(scenario) else best,
        robot_durations=profiles.durations,
        chart_bound=chart_bound,
        candidates=accepted,
        rejected=pool.rejected,
        nlp=tuple(solutions),
        stages=dict(stages.seconds),
        dt=dt,
        jerk=jerk,
    )


def has_jerk_limit(scenario: Scenario) -> bool:
    """Whether an arm of the scenario has a ``jerk_limit`` (then the returned schedule is jerk-limited)."""
    return any(arm.jerk_limit is not None for arm in scenario.arms)


def _jerk_limited(scenario: Scenario, accepted: tuple[Candidate, ...], dt: float, stages: _Stages) -> JerkPlan:
    from coordchart.schedule.jerk import jerk_limited  # CasADi costs start-up; only jerk-limited runs need it here

    return stages.timed("jerk", lambda: jerk_limited(scenario, accepted, dt))


def _handshake_plan(scenario: Scenario, chart: CoordinationChart, best: Candidate, dt: float) -> Candidate:
    """The fastest schedule as run with its handshakes on time, verified like every other candidate.

    Raises
    ------
    PlanningError
        If it does not pass verification.
    """
    from coordchart.schedule.execution import handshake_plan

    plan = handshake_plan(scenario, chart, best.motion)
    candidate = realize(scenario, f"{best.name}, handshake plan", plan.motion, dt)
    if isinstance(candidate, str):
        raise PlanningError(f"the handshake plan did not pass verification: {candidate}")
    return candidate


def check_dt(dt: float) -> None:
    """Refuse a sample step outside :data:`DT_RANGE` with a sentence naming ``--dt``.

    Raises
    ------
    ScenarioError
    """
    low, high = DT_RANGE
    if not (isinstance(dt, (int, float)) and low <= dt <= high):
        raise ScenarioError(f"--dt must be between {low:g} and {high:g} s, got {dt!r}")


def kept_margin(scenario: Scenario) -> float:
    """Least link gap beyond the clearance a returned schedule keeps in this cell, length unit."""
    return KEPT_SHARE * baselines.plan_margin(scenario)


def _check_end_slack(scenario: Scenario) -> None:
    """Refuse a start or goal that keeps less than :func:`kept_margin` beyond the clearance.

    Every schedule starts and ends there at rest, so none could be returned;
    links touching at rest with a safe distance of zero are the usual case.

    Raises
    ------
    NoCoordinationError
    """
    kept = kept_margin(scenario)
    for label, s in (("start (s1, s2) = (0, 0)", 0.0), ("goal (s1, s2) = (1, 1)", 1.0)):
        slack = float(scenario.margin(s, s))
        if slack < kept:
            raise NoCoordinationError(
                f"the arms' link surfaces keep only {slack:.3g} beyond the clearance at the {label}, less than the "
                f"{kept:.3g} every returned schedule keeps: the arms touch there"
            )


def _attempt(stages: _Stages, stage: str, make: Callable[[], Motion | None]) -> Motion | None:
    try:
        return stages.timed(stage, make)
    except PlanningError:
        return None


def _run_nlp(
    scenario: Scenario,
    chart: CoordinationChart,
    stages: _Stages,
    pool: CandidatePool,
    routes: list[Route],
    route_motions: dict[str, Motion | None],
    distance: ca.Function,
) -> list[NlpSolution]:
    """One NLP solve per promising route, widening the chart margin until its schedule verifies.

    The cheapest route starts from the fastest verified schedule (a baseline
    usually lies in it), every other route within :data:`PROMISING` of its
    estimated cost from its own searched schedule.
    """
    best = pool.best
    warm = []
    for k, route in enumerate(r for r in routes if r.cost <= PROMISING * routes[0].cost):
        motion = route_motions.get(route.label)
        if k == 0 and best is not None:
            warm.append((best.name, best.motion))
        elif motion is not None:
            warm.append((f"search {route.label}", motion))
    if not warm and best is not None:
        warm.append((best.name, best.motion))
    solutions: list[NlpSolution] = []
    if not warm:
        return solutions
    from coordchart.schedule.nlp import CoordinationNlp

    nlp = stages.timed("nlp", lambda: CoordinationNlp(scenario, chart, distance=distance))
    for label, motion in warm:
        start, verified = motion, False
        for margin in NLP_MARGINS + NLP_WIDER_MARGINS:
            if verified and margin in NLP_WIDER_MARGINS:
                break
            solution = stages.timed("nlp", lambda mo=start, m=margin: nlp.solve(mo, m))
            solutions.append(solution)
            name = f"nlp from {label} (margin {margin:g})"
            if solution.curve is None:
                pool.consider(name, None, f"IPOPT diverged: {solution.status}")
                continue
            timed = _attempt(stages, "time laws", partial(time_curve, scenario, settled(solution.curve)))
            if pool.consider(name, timed):
                verified = True
                # The next, smaller margin starts from the fastest schedule verified so far.
                start = pool.best.motion if pool.best else start
    return solutions


def _run_time_domain_nlp(
    scenario: Scenario, chart: CoordinationChart, stages: _Stages, pool: CandidatePool, distance: ca.Function
) -> list[ArmTimeLaws]:
    """The time-domain NLP from the fastest verified schedule, its chart margin shrinking while it verifies.

    Each solution's coordination curve is retimed exactly. Once a smaller
    margin no longer verifies, the curve is bisected between the last one that
    did and the one that did not (:func:`~coordchart.schedule.nlp.blended`), which brings
    the schedule as close to the obstacle as the exact geometry allows.
    """
    from coordchart.schedule.nlp import TimeDomainNlp

    best = pool.best
    assert best is not None
    nlp = stages.timed("nlp", lambda: TimeDomainNlp(scenario, chart, distance=distance))
    solutions = stages.timed("nlp", lambda: nlp.solve(best.motion, TIME_DOMAIN_MARGINS))
    label = f"time-domain nlp from {best.name}"
    verified: tuple[QuadraticCurve, float] | None = None
    for margin, solution in zip(TIME_DOMAIN_MARGINS, solutions, strict=False):
        name = f"{label} (margin {margin:g})"
        if solution.curve is None:
            pool.consider(name, None, f"IPOPT diverged: {solution.status}")
            break
        curve = settled(solution.curve)
        motion = _attempt(stages, "time laws", partial(time_curve, scenario, curve))
        if pool.consider(name, motion, "no time law on the NLP's curve"):
            verified = (curve, pool.accepted[-1].planned_duration)
            continue
        if verified is not None:
            _bisect_blends(scenario, stages, pool, name, verified, curve)
        break
    return solutions


def _bisect_blends(
    scenario: Scenario,
    stages: _Stages,
    pool: CandidatePool,
    name: str,
    verified: tuple[QuadraticCurve, float],
    bolder: QuadraticCurve,
) -> None:
    """Bisect the share of ``bolder`` in a blend with the verified curve; keep the fastest blend that verifies."""
    from coordchart.schedule.nlp import blended

    safe, unsafe = 0.0, 1.0
    kept: tuple[float, Motion] | None = None
    for _ in range(BLEND_STEPS):
        share = 0.5 * (safe + unsafe)
        motion = _attempt(stages, "time laws", partial(time_curve, scenario, blended(verified[0], bolder, share)))
        if motion is not None and _clear_enough(scenario, stages, motion):
            safe, kept = share, (share, motion)
        else:
            unsafe = share
    if kept is not None and kept[1].duration < verified[1]:
        pool.consider(f"{name} blended {kept[0]:g}", kept[1])


def _clear_enough(scenario: Scenario, stages: _Stages, motion: Motion) -> bool:
    """Whether a planned motion verifies and keeps :func:`kept_margin` beyond the clearance."""
    check = stages.timed("verification", lambda: verify_motion(scenario, motion))
    return check.passed and short_of_margin(scenario, check) is None


def short_of_margin(scenario: Scenario, verification: Verification) -> str | None:
    """Why a verified schedule keeps too little beyond the clearance (:func:`kept_margin`), or ``None``.

    Verified but touching is not enough: the slightest timing error or rounding downstream would collide.
    """
    slack, kept = verification.min_clearance - scenario.clearance, kept_margin(scenario)
    return f"keeps only {slack:.3g} beyond the clearance, less than {kept:.3g}" if slack < kept else None


def realize(scenario: Scenario, name: str, motion: Motion, dt: float) -> Candidate | str:
    """Verify a motion, sample it at ``dt`` and verify the samples; a :class:`Candidate` or why it failed."""
    planned = verify_motion(scenario, motion)
    trajectory, timed = sample(scenario, motion, dt)
    verification = planned.joined(verify_trajectory(scenario, trajectory))
    if not verification.passed:
        return "; ".join(verification.failures)
    return Candidate(name, trajectory.duration, trajectory, verification, timed, motion.duration)
