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
from coordchart.chart.types import FloatArray
from coordchart.schedule import baselines
from coordchart.schedule.bounds import chart_lower_bound
from coordchart.schedule.motion import MonotoneCurve, Motion, QuadraticCurve, sample, settled, time_curve
from coordchart.schedule.result import Candidate, Result
from coordchart.schedule.search import Route, find_routes
from coordchart.schedule.verify import Verification, verify_motion, verify_trajectory

if TYPE_CHECKING:
    import casadi as ca
    from coordchart.schedule.jerk import JerkPlan
    from coordchart.schedule.nlp import ArmTimeLaws, NlpSolution

#: Chart-distance margins (units of s) the path-rate NLP keeps, solved in turn from each warm start; each solve
#: after the first starts from the fastest schedule its chain has verified so far.
NLP_MARGINS = (0.002, 0.001)
#: Wider margins tried only when none of :data:`NLP_MARGINS` gave a verified schedule.
NLP_WIDER_MARGINS = (0.006, 0.015)
#: Chart-distance margins (units of s) of the time-domain NLP, solved in turn, each from the last.
TIME_DOMAIN_MARGINS = (0.002, 0.00025)
#: Margins of the time-domain NLP tried one at a time, from its warm start, only if the first of
#: :data:`TIME_DOMAIN_MARGINS` did not screen clear.
TIME_DOMAIN_WIDER_MARGINS = (0.006, 0.015)
#: Bisection steps between the last clear and the first unclear time-domain curve.
BLEND_STEPS = 8
#: Points along a coordination curve at which its clearance is screened before it is timed.
SCREEN_POINTS = 2001
#: Lowest dips of the screen sampled again, finer.
SCREEN_DIPS = 8
#: Chart columns used for planning: the search, the NLP and the screens work at this resolution or
#: coarser, and every schedule is checked on the exact geometry, so ``chart.json``'s 401 are not needed.
PLANNING_COLUMNS = 201
#: With ``nlp="auto"`` the NLP runs only if the fastest verified schedule is more than this share above
#: the chart lower bound (nothing can be gained below it).
NLP_WORTHWHILE = 0.02
#: Refinement share of the searched routes' first laws (:func:`~coordchart.schedule.motion.time_curve`): they
#: are warm starts, and only a route that may win is timed again at the curves' own share.
ROUTE_CONVERGENCE = 1e-2
#: How much slower than the best a route's first law may be and the route still be timed finely: those laws
#: came within 1.9 % of the fine ones on the bundled cells.
ROUTE_SLACK = 0.03
#: Routes whose estimated cost is within this factor of the cheapest get an NLP solve.
PROMISING = 1.25
#: Share of the planning margin (:func:`~coordchart.schedule.baselines.plan_margin`) a returned schedule keeps as its
#: least link gap beyond the clearance: the baselines plan with the full margin at sampled times.
KEPT_SHARE = 0.5
#: Verified schedules, fastest first, whose handshake plans are tried until one verifies.
HANDSHAKE_PLAN_TRIES = 3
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
        # A searched route is recorded rejected while it seems too slow to time; once timed it is judged anew.
        self.rejected.pop(name, None)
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
        timing, and it never waits for a handshake on time. Should its plan fail
        verification, the next fastest schedule's is returned (:func:`_handshake_plan`).
        Not with ``smooth`` or a ``jerk_limit`` (its braking is acceleration-limited only).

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
    coarse = {r.label: partial(time_curve, scenario, r.curve, ROUTE_CONVERGENCE) for r in routes}
    searched = _SearchedRoutes(routes, {label: _attempt(stages, "time laws", law) for label, law in coarse.items()})
    threshold = (1.0 + NLP_WORTHWHILE) * chart_bound
    if nlp == "auto":
        searched.time_contenders(scenario, stages, pool, ceiling=threshold)  # a route may make the NLP needless
    fastest = pool.best.planned_duration if pool.best else np.inf
    worthwhile = nlp == "always" or (nlp == "auto" and fastest > threshold)
    solutions: list[NlpSolution | ArmTimeLaws] = []
    if worthwhile and (routes or pool.best is not None):
        from coordchart.schedule.nlp import chart_distance  # CasADi costs start-up; most cells never need the NLP

        distance = stages.timed("nlp", lambda: chart_distance(chart))
        solutions.extend(_run_nlp(scenario, chart, stages, pool, routes, searched.coarse, distance))
        searched.time_contenders(scenario, stages, pool)  # one may be the time-domain NLP's start
        if pool.best is not None:
            solutions.extend(_run_time_domain_nlp(scenario, chart, stages, pool, distance))
    searched.time_contenders(scenario, stages, pool)
    jerk_limited = smooth or has_jerk_limit(scenario)
    if jerk_limited:
        searched.time_all(scenario, stages, pool)
    best = pool.best
    if best is None:
        raise PlanningError(
            "no candidate schedule passed verification: " + "; ".join(f"{k}: {v}" for k, v in pool.rejected.items())
        )
    accepted = tuple(sorted(pool.accepted, key=lambda c: c.planned_duration))
    jerk = _jerk_limited(scenario, accepted, dt, stages) if jerk_limited else None
    if handshake_plan:
        best = stages.timed("handshakes", partial(_handshake_plan, scenario, chart, pool))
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


def _handshake_plan(scenario: Scenario, chart: CoordinationChart, pool: CandidatePool) -> Candidate:
    """The fastest schedule as run with its handshakes on time, verified like every other candidate.

    Should that plan fail verification (or its handshakes deadlock), the
    next fastest verified schedule's is tried, up
    to :data:`HANDSHAKE_PLAN_TRIES` of them; each failure is recorded in
    ``pool.rejected`` under ``"<name>, handshake plan"``.

    Raises
    ------
    PlanningError
        If none of them passes verification.
    """
    from coordchart.schedule.execution import handshake_plan

    tried = sorted(pool.accepted, key=lambda c: c.planned_duration)[:HANDSHAKE_PLAN_TRIES]
    for candidate in tried:
        name = f"{candidate.name}, handshake plan"
        try:
            planned = realize(scenario, name, handshake_plan(scenario, chart, candidate.motion).motion, pool.dt)
        except PlanningError as error:
            planned = str(error)
        if isinstance(planned, str):
            pool.rejected[name] = planned
        elif (shortfall := short_of_margin(scenario, planned.verification)) is not None:
            pool.rejected[name] = shortfall
        else:
            return planned
    raise PlanningError(
        f"the handshake plan of none of the {len(tried)} fastest schedules passed verification (see rejected; "
        f"without --handshake-plan the fastest schedule stands): {pool.rejected[f'{tried[0].name}, handshake plan']}"
    )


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


@dataclass
class _SearchedRoutes:
    """The searched routes, each timed coarsely as a warm start and finely only once it may win.

    Parameters
    ----------
    routes : list of Route
    coarse : dict
        Each route's law at :data:`ROUTE_CONVERGENCE` by label (``None`` where it has none).
    """

    routes: list[Route]
    coarse: dict[str, Motion | None]
    settled: set[str] = field(default_factory=set)

    def time_contenders(
        self, scenario: Scenario, stages: _Stages, pool: CandidatePool, ceiling: float = np.inf
    ) -> None:
        """Time finely, and offer to the pool, every route not yet timed that may beat the best and ``ceiling``.

        A route may win while its coarse law is within :data:`ROUTE_SLACK` of
        the better of the fastest candidate's planned duration and ``ceiling``
        (s); the others are recorded as rejected, with why.
        """
        best = pool.best
        limit = (1.0 + ROUTE_SLACK) * min(ceiling, best.planned_duration if best else np.inf)
        for route in self.routes:
            name, coarse = f"search {route.label}", self.coarse.get(route.label)
            if route.label in self.settled:
                continue
            if coarse is None:
                pool.rejected[name] = "no time law on the route's curve"
            elif coarse.duration < limit:
                self._time(scenario, stages, pool, route)
            else:
                slower = best.name if best else "the NLP's threshold"
                pool.rejected[name] = f"its curve takes {coarse.duration:.4f} s or so, slower than {slower}"

    def time_all(self, scenario: Scenario, stages: _Stages, pool: CandidatePool) -> None:
        """Time finely, and offer, every route not yet timed that has a coarse law.

        For the jerk-limited schedule, which smooths every candidate: a slower
        route may smooth into the fastest (transit_a with jerk limits: its route
        1 gives 1.465 s, against 1.602 s from the interlock).
        """
        for route in self.routes:
            if route.label not in self.settled and self.coarse.get(route.label) is not None:
                self._time(scenario, stages, pool, route)

    def _time(self, scenario: Scenario, stages: _Stages, pool: CandidatePool, route: Route) -> None:
        self.settled.add(route.label)
        _timed(scenario, stages, pool, f"search {route.label}", route.curve, "no time law on the route's curve")


def _run_nlp(
    scenario: Scenario,
    chart: CoordinationChart,
    stages: _Stages,
    pool: CandidatePool,
    routes: list[Route],
    route_motions: dict[str, Motion | None],
    distance: ca.Function,
) -> list[NlpSolution]:
    """A chain of NLP solves per promising route: :data:`NLP_MARGINS` in turn, the wider ones only if none verified.

    The cheapest route starts from the fastest verified schedule (a baseline
    usually lies in it), every other route within :data:`PROMISING` of its
    estimated cost from its own searched schedule; each later solve of a
    chain starts from the fastest verified schedule of that chain, its start
    included. A curve is timed only if it passes the screen (:func:`_screened`).
    """
    best = pool.best
    warm: list[tuple[str, Motion, float]] = []  # label, motion, planned duration if verified (else inf)
    for k, route in enumerate(r for r in routes if r.cost <= PROMISING * routes[0].cost):
        motion = route_motions.get(route.label)
        if k == 0 and best is not None:
            warm.append((best.name, best.motion, best.planned_duration))
        elif motion is not None:
            warm.append((f"search {route.label}", motion, np.inf))
    if not warm and best is not None:
        warm.append((best.name, best.motion, best.planned_duration))
    solutions: list[NlpSolution] = []
    if not warm:
        return solutions
    from coordchart.schedule.nlp import CoordinationNlp

    nlp = stages.timed("nlp", lambda: CoordinationNlp(scenario, chart, distance=distance))
    for label, start, fastest in warm:
        verified = False
        for margin in NLP_MARGINS + NLP_WIDER_MARGINS:
            if verified and margin in NLP_WIDER_MARGINS:
                break
            solution = stages.timed("nlp", lambda mo=start, m=margin: nlp.solve(mo, m))
            solutions.append(solution)
            name = f"nlp from {label} (margin {margin:g})"
            if solution.curve is None:
                pool.consider(name, None, f"IPOPT diverged: {solution.status}")
                continue
            curve = settled(solution.curve)
            if _screened(scenario, stages, pool, name, curve) and _timed(scenario, stages, pool, name, curve):
                verified = True
                timed = pool.accepted[-1]
                if timed.planned_duration < fastest:
                    start, fastest = timed.motion, timed.planned_duration
    return solutions


def _run_time_domain_nlp(
    scenario: Scenario, chart: CoordinationChart, stages: _Stages, pool: CandidatePool, distance: ca.Function
) -> list[ArmTimeLaws]:
    """The time-domain NLP from the fastest verified schedule, its chart margin shrinking while it screens clear.

    :data:`TIME_DOMAIN_MARGINS` are solved in turn, each from the last; if
    not even the first one's curve passes the screen (:func:`_screened`),
    each of :data:`TIME_DOMAIN_WIDER_MARGINS` is tried from the start until
    one does. Once a margin's curve no longer passes, the curve is bisected
    between the last one that did and the one that did not
    (:func:`~coordchart.schedule.nlp.blended`), which brings the schedule as
    close to the obstacle as the exact geometry allows. Only the boldest
    curve that screened clear is timed exactly and verified; the ones before
    it are timed only if it fails.
    """
    from coordchart.schedule.nlp import TimeDomainNlp

    best = pool.best
    assert best is not None
    nlp = stages.timed("nlp", lambda: TimeDomainNlp(scenario, chart, distance=distance))
    solutions: list[ArmTimeLaws] = []
    for margins in (TIME_DOMAIN_MARGINS, *((m,) for m in TIME_DOMAIN_WIDER_MARGINS)):
        chain = stages.timed("nlp", lambda m=margins: nlp.solve(best.motion, m))
        solutions.extend(chain)
        clear = _screened_chain(scenario, stages, pool, f"time-domain nlp from {best.name}", margins, chain)
        if clear:
            break
    for name, curve in reversed(clear):
        if _timed(scenario, stages, pool, name, curve):
            break
    return solutions


def _screened_chain(
    scenario: Scenario,
    stages: _Stages,
    pool: CandidatePool,
    label: str,
    margins: tuple[float, ...],
    chain: list[ArmTimeLaws],
) -> list[tuple[str, QuadraticCurve]]:
    """The named curves of a chain of solves that pass the screen, in order, and the blends that do, boldest last."""
    clear: list[tuple[str, QuadraticCurve]] = []
    for margin, solution in zip(margins, chain, strict=False):
        name = f"{label} (margin {margin:g})"
        if solution.curve is None:
            pool.consider(name, None, f"IPOPT diverged: {solution.status}")
            break
        curve = settled(solution.curve)
        if not _screened(scenario, stages, pool, name, curve):
            if clear:
                clear.extend(_bisected_blends(scenario, stages, clear[-1], curve))
            break
        clear.append((name, curve))
    return clear


def _bisected_blends(
    scenario: Scenario, stages: _Stages, clear: tuple[str, QuadraticCurve], bolder: QuadraticCurve
) -> list[tuple[str, QuadraticCurve]]:
    """The blends with ``bolder`` that pass the screen while its share is bisected, boldest last (maybe none)."""
    from coordchart.schedule.nlp import blended

    passed = []
    safe, unsafe = 0.0, 1.0
    for _ in range(BLEND_STEPS):
        share = 0.5 * (safe + unsafe)
        mix = blended(clear[1], bolder, share)
        if stages.timed("verification", lambda m=mix: screened_slack(scenario, m)) >= kept_margin(scenario):
            safe = share
            passed.append((f"{clear[0]} blended {share:g}", mix))
        else:
            unsafe = share
    return passed


def screened_slack(scenario: Scenario, curve: QuadraticCurve) -> float:
    """Least link gap beyond the clearance along a coordination curve, length unit.

    Sampled at :data:`SCREEN_POINTS`, then at :data:`SCREEN_POINTS` again
    across the :data:`SCREEN_DIPS` lowest dips, so the least value is found
    to well within the kept margin. The gap depends on where the arms are,
    not when, so a curve can be screened before it is timed; the schedule
    timed on it is verified with certified clearance all the same.
    """
    sigma = np.linspace(0.0, 1.0, SCREEN_POINTS)
    slack = _slack_along(scenario, curve, sigma)
    dips = np.flatnonzero((slack[1:-1] <= slack[:-2]) & (slack[1:-1] <= slack[2:])) + 1
    lowest = dips[np.argsort(slack[dips])[:SCREEN_DIPS]]
    if lowest.size == 0:
        return float(slack.min())
    step = sigma[1] - sigma[0]
    finer = (sigma[lowest, None] + np.linspace(-step, step, SCREEN_POINTS // SCREEN_DIPS)).ravel()
    return float(min(slack.min(), _slack_along(scenario, curve, finer).min()))


def _slack_along(scenario: Scenario, curve: QuadraticCurve, sigma: FloatArray) -> FloatArray:
    """Link gap beyond the clearance at curve parameters ``sigma`` (shape (n,)), length unit."""
    s = curve.evaluate(sigma)[0]
    return scenario.margin(s[:, 0], s[:, 1])


def _screened(scenario: Scenario, stages: _Stages, pool: CandidatePool, name: str, curve: QuadraticCurve) -> bool:
    """Whether a curve keeps :func:`kept_margin` on the screen (:func:`screened_slack`); why not is recorded."""
    slack, kept = stages.timed("verification", lambda: screened_slack(scenario, curve)), kept_margin(scenario)
    if slack < kept:
        pool.rejected[name] = f"its curve keeps only {slack:.3g} beyond the clearance, less than {kept:.3g}"
    return slack >= kept


def _timed(
    scenario: Scenario,
    stages: _Stages,
    pool: CandidatePool,
    name: str,
    curve: MonotoneCurve | QuadraticCurve,
    missing: str = "no time law on the NLP's curve",
) -> bool:
    """Time a curve exactly and offer the schedule to the pool (``missing``: why, if it has no law); whether it
    verified."""
    motion = _attempt(stages, "time laws", partial(time_curve, scenario, curve))
    return pool.consider(name, motion, missing)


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
