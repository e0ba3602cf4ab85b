"""The chain of NLP solves: from the searched routes and the fastest schedule, each curve screened, timed and verified.

A chain solves with a wide chart offset first, then tighter ones, each from
the last; a curve that does not screen clear on the exact geometry is
blended back toward the last one that did.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
from typing import TYPE_CHECKING

import numpy as np

from ...chart.coordination import CoordinationChart
from ...chart.scenario import Scenario
from ...chart.types import FloatArray
from ..checking.acceptance import kept_margin
from ..model.curves import MonotoneCurve, QuadraticCurve, settled
from ..model.motion import Motion
from ..planning.search import Route
from ..timing.arms import time_curve
from .candidates import CandidatePool, _attempt, _Stages

if TYPE_CHECKING:
    import casadi as ca

    from ..planning.nlp.common import NlpSolution
    from ..planning.nlp.time_domain import ArmTimeLaws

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
#: How much slower than the best a route's first law may be and the route still be timed finely: those laws
#: came within 1.9 % of the fine ones on the bundled cells.
ROUTE_SLACK = 0.03
#: Routes whose estimated cost is within this factor of the cheapest get an NLP solve.
PROMISING = 1.25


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
    from ..planning.nlp.path_rate import CoordinationNlp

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
    (:func:`~coordchart.schedule.planning.nlp.time_domain.blended`), which brings the schedule as
    close to the obstacle as the exact geometry allows. Only the boldest
    curve that screened clear is timed exactly and verified; the ones before
    it are timed only if it fails.
    """
    from ..planning.nlp.time_domain import TimeDomainNlp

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
    from ..planning.nlp.time_domain import blended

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
