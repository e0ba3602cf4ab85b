"""The planning pipeline: chart, baselines, route search, NLP, time laws, verification.

``result = schedule.solve(scenario)`` returns the fastest schedule that passed
independent verification, among the NLP results, the searched routes and
the baselines, so it is never slower than a verified baseline.

Every schedule is planned and verified as a continuous motion and only
then sampled at ``dt``: the plan is the same at every sample rate, and the
exported trajectory is the plan stretched by less than one step.
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import nullcontext
from functools import partial
from typing import TYPE_CHECKING

import numpy as np

from ...chart.coordination import CoordinationChart, build_chart
from ...chart.scenario import Scenario, load_scenario
from ...errors import NoCoordinationError, PlanningError, ScenarioError, recording_interrupts
from ..checking.acceptance import kept_standoff, realize, short_of_standoff
from ..model.candidate import Candidate
from ..model.provenance import Provenance
from ..model.sampling import check_dt
from ..planning.baselines import BASELINES
from ..planning.chart_bound import chart_lower_bound
from ..planning.search import find_routes
from ..report.result import Result
from ..timing.arms import arm_profiles, time_curve
from . import EFFORTS
from .candidates import CandidatePool, Stages, attempt
from .nlp_chain import SearchedRoutes, run_path_rate_nlps, run_time_domain_nlp

if TYPE_CHECKING:
    from ..planning.jerk.arms import PendingJerkProfiles
    from ..planning.jerk.plan import JerkPlan
    from ..planning.nlp.common import NlpSolution
    from ..planning.nlp.time_domain import ArmTimeLaws

#: Chart columns used for planning: the search, the NLP and the screens work at this resolution or
#: coarser, and every schedule is checked on the exact geometry, so ``chart.json``'s 401 are not needed.
PLANNING_COLUMNS = 201
#: With ``nlp="auto"`` the NLP runs only if the fastest verified schedule is more than this share above
#: the chart lower bound (nothing can be gained below it).
NLP_WORTHWHILE = 0.02
#: Refinement share of the searched routes' first laws (:func:`~coordchart.schedule.timing.arms.time_curve`): they
#: are warm starts, and only a route that may win is timed again at the curves' own share.
ROUTE_CONVERGENCE = 1e-2
#: Time intervals of the second, finer time-domain NLP of ``effort="max"``, and the refinement share to which
#: its curves are timed (:func:`~coordchart.schedule.timing.arms.time_curve`): where one arm rides its speed
#: limit while the other brakes, the timing along the curve gives back what a coarser law loses.
FINE_INTERVALS = 96
FINE_CONVERGENCE = 1e-5
#: Verified schedules, fastest first, whose handshake plans are tried until one verifies.
HANDSHAKE_PLAN_TRIES = 3


def solve(
    scenario: Scenario | str,
    dt: float = 1e-3,
    columns: int = PLANNING_COLUMNS,
    nlp: str = "auto",
    smooth: bool = False,
    handshake_plan: bool = False,
    progress: Callable[[str], None] | None = None,
    effort: str = "default",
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
        Also make the jerk-limited schedule (:mod:`coordchart.schedule.planning.jerk.plan`) when the
        scenario has no ``jerk_limit`` (with one it is always made, and returned).
    handshake_plan : bool
        Return the fastest schedule as run with its handshakes on time
        (:func:`~coordchart.schedule.execution.plan.handshake_plan`): safe whatever the
        timing, and it never waits for a handshake on time. Should its plan fail
        verification, the next fastest schedule's is returned (:func:`_handshake_plan`).
        Not with ``smooth`` or a ``jerk_limit`` (its braking is acceleration-limited only).
    progress : callable or None
        Called with each stage's name (``"chart"``, ``"time laws"``, ``"bound"``, ``"baselines"``, ``"search"``,
        ``"nlp"``, ``"verification"``, ...) as the pipeline moves on to it.
    effort : {"default", "max"}
        ``"max"`` refines the time-domain NLP's schedule once more, from its
        result, on a mesh of :data:`FINE_INTERVALS` timed to :data:`FINE_CONVERGENCE`:
        a few seconds more where the NLP runs, for the last tenth of a per cent.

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
        No candidate passed verification, or with ``handshake_plan`` no handshake plan did.
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    check_dt(dt)
    if nlp not in ("auto", "always", "never"):
        raise ValueError(f"nlp must be 'auto', 'always' or 'never', got {nlp!r}")
    if effort not in EFFORTS:
        raise ValueError(f"effort must be 'default' or 'max', got {effort!r}")
    if handshake_plan and (smooth or has_jerk_limit(scenario)):
        raise ScenarioError(
            "--handshake-plan cannot be combined with --smooth or a jerk_limit: its braking for the handshakes "
            "keeps the acceleration limits only"
        )
    _check_end_slack(scenario)
    # IPOPT (through CasADi) swallows a Ctrl-C and returns: noting it lets the NLPs raise it again.
    with recording_interrupts():
        return _planned(scenario, dt, columns, nlp, smooth, handshake_plan, Stages(progress), effort)


def _planned(
    scenario: Scenario,
    dt: float,
    columns: int,
    nlp: str,
    smooth: bool,
    handshake_plan: bool,
    stages: Stages,
    effort: str = "default",
) -> Result:
    """The pipeline behind :func:`solve`, its arguments checked."""
    jerk_limited = smooth or has_jerk_limit(scenario)
    # Each arm's own jerk-limited law needs nothing from the plan: both are solved (forked) meanwhile.
    with _pending_jerk_laws(scenario) if jerk_limited else nullcontext() as own_jerk:
        chart = stages.timed("chart", lambda: build_chart(scenario, columns=columns))
        connectivity = stages.timed("chart", chart.connectivity)
        if connectivity.blocked:
            raise NoCoordinationError(connectivity.message)
        profiles = stages.timed("time laws", lambda: arm_profiles(scenario))
        chart_bound = stages.timed("bound", lambda: chart_lower_bound(scenario, chart, profiles.bounds))
        pool = CandidatePool(scenario, dt, stages)
        for name, rule in BASELINES.items():
            pool.consider(
                Provenance.start(name), attempt(stages, "baselines", partial(rule, scenario, chart, profiles))
            )
        routes = stages.timed("search", lambda: find_routes(scenario, chart, profiles.durations))
        coarse = {r.label: partial(time_curve, scenario, r.curve, ROUTE_CONVERGENCE) for r in routes}
        searched = SearchedRoutes(routes, {label: attempt(stages, "time laws", law) for label, law in coarse.items()})
        threshold = (1.0 + NLP_WORTHWHILE) * chart_bound
        if nlp == "auto":
            searched.time_contenders(scenario, stages, pool, ceiling=threshold)  # a route may make the NLP needless
        fastest = pool.best.planned_duration if pool.best else np.inf
        worthwhile = nlp == "always" or (nlp == "auto" and fastest > threshold)
        solutions: list[NlpSolution | ArmTimeLaws] = []
        if worthwhile and (routes or pool.best is not None):
            from ..planning.nlp.common import chart_distance

            distance = stages.timed("nlp", lambda: chart_distance(chart))
            solutions.extend(run_path_rate_nlps(scenario, chart, stages, pool, routes, searched.coarse, distance))
            searched.time_contenders(scenario, stages, pool)  # one may be the time-domain NLP's start
            if pool.best is not None:
                solutions.extend(run_time_domain_nlp(scenario, chart, stages, pool, distance))
            if pool.best is not None and effort == "max":
                solutions.extend(
                    run_time_domain_nlp(scenario, chart, stages, pool, distance, FINE_INTERVALS, FINE_CONVERGENCE)
                )
        searched.time_contenders(scenario, stages, pool)
        if own_jerk is not None:
            searched.time_all(scenario, stages, pool)
        best = pool.best
        if best is None:
            raise PlanningError(
                "no candidate schedule passed verification: " + "; ".join(f"{k}: {v}" for k, v in pool.rejected.items())
            )
        accepted = tuple(sorted(pool.accepted, key=lambda c: c.planned_duration))
        jerk = _jerk_limited(scenario, chart, accepted, dt, stages, own_jerk) if own_jerk is not None else None
        if handshake_plan:
            best = stages.timed("handshakes", partial(_handshake_plan, scenario, chart, pool))
        return Result(
            scenario=scenario,
            chart=chart,
            best=jerk.candidate if jerk is not None and has_jerk_limit(scenario) else best,
            robot_durations=profiles.durations,
            chart_lower_bound=chart_bound,
            candidates=accepted,
            rejected=pool.rejected,
            nlp=tuple(solutions),
            stages=dict(stages.seconds),
            dt=dt,
            jerk=jerk,
        )


def _pending_jerk_laws(scenario: Scenario) -> PendingJerkProfiles:
    """Both arms' own jerk-limited laws, started now (CasADi is imported only for a jerk-limited solve)."""
    from ..planning.jerk.arms import PendingJerkProfiles

    return PendingJerkProfiles.start(scenario)


def has_jerk_limit(scenario: Scenario) -> bool:
    """Whether an arm of the scenario has a ``jerk_limit`` (then the returned schedule is jerk-limited)."""
    return any(arm.jerk_limit is not None for arm in scenario.arms)


def _jerk_limited(
    scenario: Scenario,
    chart: CoordinationChart,
    accepted: tuple[Candidate, ...],
    dt: float,
    stages: Stages,
    own: PendingJerkProfiles,
) -> JerkPlan:
    from ..planning.jerk.plan import jerk_limited

    return stages.timed("jerk", lambda: jerk_limited(scenario, chart, accepted, dt, own))


def _handshake_plan(scenario: Scenario, chart: CoordinationChart, pool: CandidatePool) -> Candidate:
    """The fastest schedule as run with its handshakes on time, verified like every other candidate.

    Should that plan fail verification (or its handshakes deadlock), the
    next fastest verified schedule's is tried, up
    to :data:`HANDSHAKE_PLAN_TRIES` of them; each failure is recorded in
    ``pool.rejected`` under its label, ``"<label> > handshake plan"``.

    Raises
    ------
    PlanningError
        If none of them passes verification.
    """
    from ..execution.plan import handshake_plan

    tried = sorted(pool.accepted, key=lambda c: c.planned_duration)[:HANDSHAKE_PLAN_TRIES]
    for candidate in tried:
        made = candidate.provenance.then("handshake plan")
        try:
            planned = realize(scenario, made, handshake_plan(scenario, chart, candidate.motion).motion, pool.dt)
        except PlanningError as error:
            planned = str(error)
        if isinstance(planned, str):
            pool.reject(made, planned)
        elif (shortfall := short_of_standoff(scenario, planned.verification)) is not None:
            pool.reject(made, shortfall)
        else:
            return planned
    first = tried[0].provenance.then("handshake plan").label
    raise PlanningError(
        f"the handshake plan of none of the {len(tried)} fastest schedules passed verification (see rejected; "
        f"without --handshake-plan the fastest schedule stands): {pool.rejected[first]}"
    )


def _check_end_slack(scenario: Scenario) -> None:
    """Refuse a start or goal that keeps less than :func:`kept_standoff` beyond the clearance.

    Every schedule starts and ends there at rest, so none could be returned;
    links touching at rest with a safe distance of zero are the usual case.

    Raises
    ------
    NoCoordinationError
    """
    kept = kept_standoff(scenario)
    for label, s in (("start (s1, s2) = (0, 0)", 0.0), ("goal (s1, s2) = (1, 1)", 1.0)):
        slack = float(scenario.slack(s, s))
        if slack < kept:
            raise NoCoordinationError(
                f"the arms' link surfaces keep only {slack:.3g} beyond the clearance at the {label}, less than the "
                f"{kept:.3g} every returned schedule keeps: the arms touch there"
            )
