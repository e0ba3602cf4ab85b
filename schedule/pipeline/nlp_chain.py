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
from ..checking.acceptance import kept_standoff
from ..model.curves import MonotoneCurve, QuadraticCurve, settled
from ..model.motion import Motion
from ..model.provenance import Provenance
from ..planning.search import Route
from ..timing.arms import CURVE_CONVERGENCE, time_curve
from .candidates import CandidatePool, Stages, attempt

if TYPE_CHECKING:
    import casadi as ca

    from ..planning.nlp.common import NlpSolution
    from ..planning.nlp.time_domain import ArmTimeLaws

#: Chart offsets (units of s) the path-rate NLP keeps, solved in turn from each warm start; each solve
#: after the first starts from the fastest schedule its chain has verified so far.
PATH_RATE_OFFSETS = (0.002, 0.001)
#: Wider offsets tried only when none of :data:`PATH_RATE_OFFSETS` gave a verified schedule.
PATH_RATE_WIDER_OFFSETS = (0.006, 0.015)
#: Chart offsets (units of s) of the time-domain NLP, solved in turn, each from the last.
TIME_DOMAIN_OFFSETS = (0.002, 0.00025)
#: Chart offsets of the time-domain NLP tried one at a time, from its warm start, only if the first of
#: :data:`TIME_DOMAIN_OFFSETS` did not screen clear.
TIME_DOMAIN_WIDER_OFFSETS = (0.006, 0.015)
#: Bisection steps between the last clear and the first unclear time-domain curve.
BLEND_STEPS = 8
#: Points along a coordination curve at which its clearance is screened before it is timed.
SCREEN_POINTS = 2001
#: Lowest dips of the screen sampled again, finer.
SCREEN_DIPS = 8
#: How much slower than the best a route's first law may be and the route still be timed finely: a coarse
#: law (:data:`~coordchart.schedule.pipeline.solve.ROUTE_CONVERGENCE`) is within a few per cent of the fine one.
ROUTE_SLACK = 0.03
#: Routes whose estimated cost is within this factor of the cheapest get an NLP solve.
PROMISING = 1.25


@dataclass
class SearchedRoutes:
    """The searched routes, each timed coarsely as a warm start and finely only once it may win.

    Parameters
    ----------
    routes : list of Route
    coarse : dict
        Each route's coarse law (:data:`~coordchart.schedule.pipeline.solve.ROUTE_CONVERGENCE`) by label
        (``None`` where it has none).
    """

    routes: list[Route]
    coarse: dict[str, Motion | None]
    settled: set[str] = field(default_factory=set)

    def time_contenders(self, scenario: Scenario, stages: Stages, pool: CandidatePool, ceiling: float = np.inf) -> None:
        """Time finely, and offer to the pool, every route not yet timed that may beat the best and ``ceiling``.

        A route may win while its coarse law is within :data:`ROUTE_SLACK` of
        the better of the fastest candidate's planned duration and ``ceiling``
        (s); the others are recorded as rejected, with why.
        """
        best = pool.best
        limit = (1.0 + ROUTE_SLACK) * min(ceiling, best.planned_duration if best else np.inf)
        for route in self.routes:
            made, coarse = _searched(route), self.coarse.get(route.label)
            if route.label in self.settled:
                continue
            if coarse is None:
                pool.reject(made, "no time law on the route's curve")
            elif coarse.duration < limit:
                self._time(scenario, stages, pool, route)
            else:
                slower = best.name if best else "the NLP's threshold"
                pool.reject(made, f"its curve takes {coarse.duration:.4f} s or so, slower than {slower}")

    def time_all(self, scenario: Scenario, stages: Stages, pool: CandidatePool) -> None:
        """Time finely, and offer, every route not yet timed that has a coarse law.

        For the jerk-limited schedule, which smooths every candidate: a slower
        route may smooth into the fastest jerk-limited schedule, since smoothing
        costs each route differently.
        """
        for route in self.routes:
            if route.label not in self.settled and self.coarse.get(route.label) is not None:
                self._time(scenario, stages, pool, route)

    def _time(self, scenario: Scenario, stages: Stages, pool: CandidatePool, route: Route) -> None:
        self.settled.add(route.label)
        _timed(scenario, stages, pool, _searched(route), route.curve, "no time law on the route's curve")


def _searched(route: Route) -> Provenance:
    """How a searched route's schedule is made: ``search (route 1-2)``."""
    return Provenance.start("search", route=route.label.removeprefix("route "))


def run_path_rate_nlps(
    scenario: Scenario,
    chart: CoordinationChart,
    stages: Stages,
    pool: CandidatePool,
    routes: list[Route],
    route_motions: dict[str, Motion | None],
    distance: ca.Function,
) -> list[NlpSolution]:
    """A chain of NLP solves per promising route: :data:`PATH_RATE_OFFSETS` in turn, the wider ones if none verified.

    The cheapest route starts from the fastest verified schedule (a baseline
    usually lies in it), every other route within :data:`PROMISING` of its
    estimated cost from its own searched schedule; each later solve of a
    chain starts from the fastest verified schedule of that chain, its start
    included. A curve is timed only if it passes the screen (:func:`_screened`).
    """
    best = pool.best
    warm: list[tuple[Provenance, Motion, float]] = []  # how made, motion, planned duration if verified (else inf)
    for k, route in enumerate(r for r in routes if r.cost <= PROMISING * routes[0].cost):
        motion = route_motions.get(route.label)
        if k == 0 and best is not None:
            warm.append((best.provenance, best.motion, best.planned_duration))
        elif motion is not None:
            warm.append((_searched(route), motion, np.inf))
    if not warm and best is not None:
        warm.append((best.provenance, best.motion, best.planned_duration))
    solutions: list[NlpSolution] = []
    if not warm:
        return solutions
    from ..planning.nlp.path_rate import PathRateNlp

    nlp = stages.timed("nlp", lambda: PathRateNlp(scenario, chart, distance=distance))
    for origin, start, fastest in warm:
        verified = False
        for offset in PATH_RATE_OFFSETS + PATH_RATE_WIDER_OFFSETS:
            if verified and offset in PATH_RATE_WIDER_OFFSETS:
                break
            solution = stages.timed("nlp", lambda mo=start, m=offset: nlp.solve(mo, m))
            solutions.append(solution)
            made = origin.then("path-rate NLP", chart_offset=offset)
            if solution.curve is None:
                pool.consider(made, None, f"IPOPT diverged: {solution.status}")
                continue
            curve = settled(solution.curve)
            if _screened(scenario, stages, pool, made, curve) and _timed(scenario, stages, pool, made, curve):
                verified = True
                timed = pool.accepted[-1]
                if timed.planned_duration < fastest:
                    start, fastest, origin = timed.motion, timed.planned_duration, timed.provenance
    return solutions


def run_time_domain_nlp(
    scenario: Scenario,
    chart: CoordinationChart,
    stages: Stages,
    pool: CandidatePool,
    distance: ca.Function,
    intervals: int | None = None,
    convergence: float = CURVE_CONVERGENCE,
) -> list[ArmTimeLaws]:
    """The time-domain NLP from the fastest verified schedule, its chart offset shrinking while it screens clear.

    :data:`TIME_DOMAIN_OFFSETS` are solved in turn, each from the last; if
    not even the first one's curve passes the screen (:func:`_screened`),
    each of :data:`TIME_DOMAIN_WIDER_OFFSETS` is tried from the start until
    one does. Once a offset's curve no longer passes, the curve is bisected
    between the last one that did and the one that did not
    (:func:`~coordchart.schedule.planning.nlp.time_domain.blended`), which brings the schedule as
    close to the obstacle as the exact geometry allows. Only the boldest
    curve that screened clear is timed exactly and verified; the ones before
    it are timed only if it fails. ``intervals`` is the mesh's
    (:data:`~coordchart.schedule.planning.nlp.time_domain.INTERVALS` if ``None``) and
    ``convergence`` the exact timing's (:func:`~coordchart.schedule.timing.arms.time_curve`).
    """
    from ..planning.nlp.time_domain import INTERVALS, TimeDomainNlp

    best = pool.best
    assert best is not None
    nlp = stages.timed("nlp", lambda: TimeDomainNlp.of_scenario(scenario, chart, intervals or INTERVALS, distance))
    solutions: list[ArmTimeLaws] = []
    for offsets in (TIME_DOMAIN_OFFSETS, *((m,) for m in TIME_DOMAIN_WIDER_OFFSETS)):
        chain = stages.timed("nlp", lambda m=offsets: nlp.solve(best.motion, m))
        solutions.extend(chain)
        mesh = {} if nlp.intervals == INTERVALS else {"intervals": nlp.intervals}
        clear = _screened_chain(scenario, stages, pool, best.provenance, offsets, chain, mesh)
        if clear:
            break
    for made, curve in reversed(clear):
        if _timed(scenario, stages, pool, made, curve, convergence=convergence):
            break
    return solutions


def _screened_chain(
    scenario: Scenario,
    stages: Stages,
    pool: CandidatePool,
    origin: Provenance,
    offsets: tuple[float, ...],
    chain: list[ArmTimeLaws],
    mesh: dict[str, int],
) -> list[tuple[Provenance, QuadraticCurve]]:
    """The curves of a chain of solves that pass the screen, in order, and the blends that do, boldest last.

    ``mesh`` (``{"intervals": N}`` or empty for the default mesh) goes into each step's provenance.
    """
    clear: list[tuple[Provenance, QuadraticCurve]] = []
    made = origin
    for offset, solution in zip(offsets, chain, strict=False):
        made = made.then("time-domain NLP", chart_offset=offset, **mesh)  # each solve of the chain starts from the last
        if solution.curve is None:
            pool.consider(made, None, f"IPOPT diverged: {solution.status}")
            break
        curve = settled(solution.curve)
        if not _screened(scenario, stages, pool, made, curve):
            if clear:
                clear.extend(_bisected_blends(scenario, stages, clear[-1], curve))
            break
        clear.append((made, curve))
    return clear


def _bisected_blends(
    scenario: Scenario, stages: Stages, clear: tuple[Provenance, QuadraticCurve], bolder: QuadraticCurve
) -> list[tuple[Provenance, QuadraticCurve]]:
    """The blends with ``bolder`` that pass the screen while its share is bisected, boldest last (maybe none)."""
    from ..planning.nlp.time_domain import blended

    passed = []
    safe, unsafe = 0.0, 1.0
    for _ in range(BLEND_STEPS):
        share = 0.5 * (safe + unsafe)
        mix = blended(clear[1], bolder, share)
        if stages.timed("verification", lambda m=mix: screened_slack(scenario, m)) >= kept_standoff(scenario):
            safe = share
            passed.append((clear[0].refined(blend=share), mix))
        else:
            unsafe = share
    return passed


def screened_slack(scenario: Scenario, curve: QuadraticCurve) -> float:
    """Least link gap beyond the clearance along a coordination curve, length unit.

    Sampled at :data:`SCREEN_POINTS`, then at :data:`SCREEN_POINTS` again
    across the :data:`SCREEN_DIPS` lowest dips, so the least value is found
    to well within the kept offset. The gap depends on where the arms are,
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
    return scenario.slack(s[:, 0], s[:, 1])


def _screened(scenario: Scenario, stages: Stages, pool: CandidatePool, made: Provenance, curve: QuadraticCurve) -> bool:
    """Whether a curve keeps :func:`kept_standoff` on the screen (:func:`screened_slack`); why not is recorded."""
    slack, kept = stages.timed("verification", lambda: screened_slack(scenario, curve)), kept_standoff(scenario)
    if slack < kept:
        pool.reject(made, f"its curve keeps only {slack:.3g} beyond the clearance, less than {kept:.3g}")
    return slack >= kept


def _timed(
    scenario: Scenario,
    stages: Stages,
    pool: CandidatePool,
    made: Provenance,
    curve: MonotoneCurve | QuadraticCurve,
    missing: str = "no time law on the NLP's curve",
    convergence: float = CURVE_CONVERGENCE,
) -> bool:
    """Time a curve exactly (to ``convergence``) and offer the schedule to the pool (``missing``: why, if it has no
    law); whether it verified."""
    motion = attempt(stages, "time laws", partial(time_curve, scenario, curve, convergence))
    return pool.consider(made, motion, missing)
