"""The planning pipeline: chart, baselines, route search, NLP, TOPPRA, verification.

``result = schedule.solve(scenario)`` returns the fastest schedule that passed
independent verification, among the NLP results, the searched routes and
the baselines, so it is never slower than a verified baseline.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from chart.coordination import CoordinationChart, build_chart
from chart.errors import NoCoordinationError, PlanningError
from chart.scenario import Scenario, load_scenario
from schedule import baselines
from schedule.bounds import chart_lower_bound
from schedule.motion import Motion, sample, time_curve
from schedule.nlp import CoordinationNlp, NlpSolution
from schedule.result import Candidate, Result
from schedule.search import find_routes
from schedule.verify import verify_trajectory

#: Chart-distance margins (units of s) tried by the NLP, in order, until its schedule verifies.
NLP_MARGINS = (0.002, 0.006, 0.015)
#: Chart columns used for planning: the search, the NLP and the screens work at this resolution or
#: coarser, and every schedule is checked on the exact geometry, so ``chart.json``'s 401 are not needed.
PLANNING_COLUMNS = 201
#: With ``nlp="auto"`` the NLP runs only if the fastest verified schedule is more than this share above
#: the chart lower bound (nothing can be gained below it).
NLP_WORTHWHILE = 0.02
#: Routes whose estimated cost is within this factor of the cheapest get an NLP solve.
PROMISING = 1.25


@dataclass
class _Stages:
    """Wall time per pipeline stage, s."""

    seconds: dict[str, float]

    def timed(self, stage: str, work: Callable):
        started = time.perf_counter()
        try:
            return work()
        finally:
            self.seconds[stage] = self.seconds.get(stage, 0.0) + time.perf_counter() - started


def solve(scenario: Scenario | str, dt: float = 1e-3, columns: int = PLANNING_COLUMNS, nlp: str = "auto") -> Result:
    """Plan the minimum-time collision-free coordination of a scenario.

    Parameters
    ----------
    scenario : Scenario or path
        A scenario, or the path of its TOML file.
    dt : float
        Sample step of the exported trajectory, s.
    columns : int
        Chart columns in s1 (the chart is kept in the result).
    nlp : {"auto", "always", "never"}
        Whether to run the NLP. ``"auto"`` skips it when a verified schedule is
        already within :data:`NLP_WORTHWHILE` of the chart lower bound, since no
        schedule can gain more than that.

    Returns
    -------
    Result

    Raises
    ------
    ScenarioError
        The scenario is invalid.
    NoCoordinationError
        No monotone collision-free coordination exists.
    PlanningError
        No candidate passed verification.
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    if not dt > 0.0:
        raise ValueError(f"dt must be positive, got {dt!r}")
    if nlp not in ("auto", "always", "never"):
        raise ValueError(f"nlp must be 'auto', 'always' or 'never', got {nlp!r}")
    stages = _Stages({})
    chart = stages.timed("chart", lambda: build_chart(scenario, columns=columns))
    connectivity = stages.timed("chart", chart.connectivity)
    if connectivity.blocked:
        raise NoCoordinationError(connectivity.message)
    profiles = stages.timed("toppra", lambda: baselines.arm_profiles(scenario))
    chart_bound = stages.timed("search", lambda: chart_lower_bound(chart, profiles.optimal))
    accepted: list[Candidate] = []
    rejected: dict[str, str] = {}

    def consider(name: str, motion: Motion | None, reason: str = "the rule gives no collision-free schedule") -> None:
        if motion is None:
            rejected[name] = reason
            return
        candidate = stages.timed("verification", lambda: realize(scenario, name, motion, dt))
        if isinstance(candidate, Candidate):
            accepted.append(candidate)
        else:
            rejected[name] = candidate

    for name, make in _baseline_rules(scenario, chart, profiles).items():
        consider(name, _attempt(stages, "baselines", make))
    routes = stages.timed("search", lambda: find_routes(scenario, chart, profiles.bounds))
    route_motions = {}
    for route in routes:
        motion = _attempt(stages, "toppra", lambda r=route: time_curve(scenario, r.curve))
        route_motions[route.label] = motion
        consider(f"search {route.label}", motion, "TOPPRA found no time law on the route's curve")
    fastest = min((c.duration for c in accepted), default=np.inf)
    worthwhile = nlp == "always" or (nlp == "auto" and fastest > (1.0 + NLP_WORTHWHILE) * chart_bound)
    solutions = _run_nlp(scenario, chart, stages, accepted, routes, route_motions, consider) if worthwhile else []
    if not accepted:
        raise PlanningError(
            "no candidate schedule passed verification: " + "; ".join(f"{k}: {v}" for k, v in rejected.items())
        )
    best = min(accepted, key=lambda c: c.duration)
    return Result(
        scenario=scenario,
        chart=chart,
        best=best,
        bounds=profiles.bounds,
        chart_bound=chart_bound,
        candidates=tuple(sorted(accepted, key=lambda c: c.duration)),
        rejected=rejected,
        nlp=tuple(solutions),
        stages=dict(stages.seconds),
        dt=dt,
    )


def _attempt(stages: _Stages, stage: str, make: Callable[[], Motion | None]) -> Motion | None:
    try:
        return stages.timed(stage, make)
    except PlanningError:
        return None


def _baseline_rules(scenario: Scenario, chart: CoordinationChart, profiles) -> dict[str, Callable]:
    rules: dict[str, Callable] = {}
    for first, label in ((0, "robot1_first"), (1, "robot2_first")):
        rules[f"min_delay_{label}"] = lambda f=first: baselines.min_delay(scenario, chart, profiles, f)
        rules[f"sequential_{label}"] = lambda f=first: _if_clear(scenario, baselines.sequential(profiles, f))
        rules[f"interlock_{label}"] = lambda f=first: _if_clear(
            scenario, baselines.interlock(scenario, chart, profiles, f)
        )
    rules["synchronized"] = lambda: baselines.synchronized(scenario)
    return rules


def _if_clear(scenario: Scenario, motion: Motion | None) -> Motion | None:
    """The motion if the chart margin says it is collision-free, else ``None``."""
    if motion is None or baselines.least_margin(scenario, motion) < baselines.PLAN_MARGIN:
        return None
    return motion


def _run_nlp(scenario, chart, stages, accepted, routes, route_motions, consider) -> list[NlpSolution]:
    """One NLP solve per promising route, widening the chart margin until its schedule verifies.

    The cheapest route starts from the fastest verified schedule (a baseline
    usually lies in it), every other route within :data:`PROMISING` of its
    estimated cost from its own searched schedule.
    """
    best = min(accepted, key=lambda c: c.duration, default=None)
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
    nlp = stages.timed("nlp", lambda: CoordinationNlp(scenario, chart))
    for label, motion in warm:
        for margin in NLP_MARGINS:
            solution = stages.timed("nlp", lambda mo=motion, m=margin: nlp.solve(mo, m))
            solutions.append(solution)
            name = f"nlp from {label}"
            if solution.curve is None:
                consider(name, None, f"IPOPT diverged: {solution.status}")
                break
            before = len(accepted)
            consider(name, _attempt(stages, "toppra", lambda c=solution.curve: time_curve(scenario, c)))
            if len(accepted) > before:
                break
    return solutions


def realize(scenario: Scenario, name: str, motion: Motion, dt: float) -> Candidate | str:
    """Sample a motion, fit it to the limits, and verify it; a :class:`Candidate` or the reason it failed.

    TOPPRA enforces limits at its grid points only; when the finite
    differences of the sampled motion exceed a limit anyway, the motion is
    slowed uniformly by the exact factor that brings it back inside (the
    chart curve, hence collision-freedom, is unchanged by a time scaling).
    """
    trajectory, timed = sample(scenario, motion, dt)
    verification = verify_trajectory(scenario, trajectory)
    excess = max(verification.velocity_ratio, np.sqrt(max(verification.acceleration_ratio, 0.0)))
    if not verification.passed and excess > 1.0:
        trajectory, timed = sample(scenario, timed.scaled(excess / 0.999), dt)
        verification = verify_trajectory(scenario, trajectory)
    if not verification.passed:
        return "; ".join(verification.failures)
    return Candidate(name, trajectory.duration, trajectory, verification, timed)

