"""A minimum-time jerk-limited time law along one rest-to-rest segment of a smoothed curve (CasADi, IPOPT).

In the path parameter ``u`` the variable ``z = (du/dt)^(3/2)`` is a C1
quadratic spline on ``N`` equal steps. The joint jerk, by the chain rule
through ``q(s(u))`` to third order, is then a polynomial in ``(z, z', z'')``,
and a rest with zero acceleration is ``z = 0`` at a finite slope (a spline of
``udot^2`` would have to follow ``(u - u0)^(4/3)`` out of a rest). Working in
the path parameter keeps the geometry fixed; a time-domain formulation would
move its knots along the path and need its geometry linearized again. Joint
velocities, accelerations and jerks are bounded at every knot and every
step's midpoint. The warm start is the chosen law along the smoothed curve,
eased from and to each rest.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ....chart.scenario import Scenario
from ....chart.types import FloatArray
from ....errors import PlanningError, raise_if_interrupted
from ...model.motion import joint_limits
from ...model.timelaw import TimeLaw
from ..nlp.site_rows import Site, SiteRows
from .curve import HermiteLaw, SmoothCurve, combined_derivatives

#: Without a ``jerk_limit`` in the scenario, ``--smooth`` limits each joint's jerk to its acceleration limit over
#: this ramp time, s: the acceleration may go from zero to its limit in 50 ms.
RAMP_TIME = 0.05
#: Share of each limit a law keeps clear of at the dense samples: between them its rates rise by at most
#: about 3e-5 of a limit (measured at 3 million samples on the bundled cells).
LIMIT_MARGIN = 1e-4
#: Time steps of a segment's law: one per this much of the chosen law's time, within the bounds below.
STEP_PER_INTERVAL = 0.006
MIN_INTERVALS, MAX_INTERVALS = 40, 200
#: Share of each limit the NLP aims at, leaving room between its checked points.
NLP_SHARE = 0.995
#: Share of a segment its warm start spends in each ramp from or to rest.
RAMP_SHARE = 0.2
#: Least slope of ``z`` leaving and reaching a rest, per segment length.
MIN_SLOPE = 1e-6
#: Nodes of the time law per NLP step, and Gauss-Legendre nodes per node step for its times.
SUBNODES = 8
GAUSS_NODES = 12
#: Where in each step (share of it) the limits are imposed by default.
SITE_SHARES = (0.0, 0.5, 1.0)
#: How much slower than its acceleration-limited law an arm's segment's first solve starts.
ROUGH_SLOWDOWN = 1.1
#: IPOPT from a guess near the optimum (:attr:`SegmentNlp.guess`): start at it, with a small barrier, rather than
#: pushed into the interior. From a coarser solution the doubled pieces of an arm's law take 8-19 iterations.
WARM_OPTIONS: dict[str, Any] = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.mu_init": 1e-4,
    "ipopt.warm_start_bound_push": 1e-6,
    "ipopt.warm_start_mult_bound_push": 1e-6,
}
#: IPOPT's convergence tolerance on a segment: its law's duration then moves by less than 1e-5 of itself against
#: IPOPT's default (1e-8), far inside the refinement's share, in a fifth fewer iterations; what the law does between
#: the sites is checked densely afterwards whatever the tolerance.
NLP_TOLERANCE = 1e-7
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(GAUSS_NODES)
#: The rule's nodes and weights on [0, 1], built once (every step of every law uses them).
_GAUSS = ((_NODES + 1.0) / 2.0, _WEIGHTS / 2.0)


@dataclass(frozen=True)
class Limits:
    """Joint limits of the four joints, each shape (4,): rad/s, rad/s^2, rad/s^3."""

    velocity: FloatArray
    acceleration: FloatArray
    jerk: FloatArray

    @staticmethod
    def slowdown(ratios: tuple[float, float, float]) -> float:
        """The least uniform slowdown (at least 1) that brings rates reaching ``ratios`` of the velocity,
        acceleration and jerk limits :data:`LIMIT_MARGIN` inside them: a factor ``f`` divides velocities by
        ``f``, accelerations by ``f^2`` and jerks by ``f^3``."""
        needed = np.array(ratios) / (1.0 - LIMIT_MARGIN)
        return float(max(1.0, needed[0], np.sqrt(needed[1]), np.cbrt(needed[2])))

    def ratios(self, qd: FloatArray, qdd: FloatArray, qddd: FloatArray) -> tuple[float, float, float]:
        """Largest share of each limit reached by rows of joint rates."""
        return tuple(  # type: ignore[return-value]
            float(np.max(np.abs(x) / lim))
            for x, lim in ((qd, self.velocity), (qdd, self.acceleration), (qddd, self.jerk))
        )


def jerk_limits(scenario: Scenario) -> tuple[FloatArray, str]:
    """The four joints' jerk limits (rad/s^3) and where they come from.

    The scenario's ``jerk_limit`` where an arm has one, otherwise its
    acceleration limit over :data:`RAMP_TIME`.
    """
    limits, sources = [], []
    for arm in scenario.arms:
        if arm.jerk_limit is not None:
            limits.append(np.asarray(arm.jerk_limit, dtype=float))
            sources.append("scenario")
        else:
            limits.append(np.asarray(arm.acceleration_limit, dtype=float) / RAMP_TIME)
            sources.append(f"acceleration_limit / {RAMP_TIME:g} s")
    source = sources[0] if sources[0] == sources[1] else f"robot1: {sources[0]}, robot2: {sources[1]}"
    return np.concatenate(limits), source


def scenario_limits(scenario: Scenario) -> Limits:
    """Velocity, acceleration and jerk limits of the four joints."""
    return Limits(*joint_limits(scenario), jerk_limits(scenario)[0])


#: A joint path's derivatives in its parameter: ``u (n,) -> (dQ/du, d2Q/du2, d3Q/du3)``, each shape (n, dof).
Geometry = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]


@dataclass
class SegmentNlp:
    """The minimum-time jerk-limited law of ``u`` from rest at ``start`` to rest at ``stop`` along a joint path.

    Formulated in ``u`` with ``z = (du/dt)^(3/2)``, a C1 quadratic spline on
    ``N`` equal steps (variables: ``z`` and ``z' = dz/du`` at the knots). Then

    - ``du/dt = z^(2/3)``, ``d2u/dt2 = (2/3) z' z^(1/3)`` and
      ``d3u/dt3 = (2/3) z z'' + (2/9) z'^2``, so the joint jerk
      ``Q3 udot^3 + 3 Q2 udot uddot + Q1 udddot`` is the polynomial
      ``Q3 z^2 + 2 Q2 z z' + Q1 ((2/3) z z'' + (2/9) z'^2)`` (``Qk`` the
      ``k``-th derivative of the joint path in ``u``);
    - from rest with zero acceleration ``z`` grows linearly (``u - u0 ~ t^3``),
      so a rest is ``z = 0`` with a finite slope and takes a finite time,
      where a spline of ``udot^2`` would have to follow ``(u - u0)^(4/3)``;
    - the geometry is fixed at the knots and step midpoints, where the bounds
      are imposed (velocity as a bound on ``z``, acceleration cubed, jerk as
      it is), so one IPOPT solve does: no sequential linearization, unlike a
      time-domain formulation whose knots move along the path.

    Parameters
    ----------
    geometry : Geometry
        The joint path's derivatives in ``u`` (``dof`` joints); asked only inside the segment.
    start, stop : float
        The segment's ends in ``u``.
    limits : Limits
        Of the ``dof`` joints.
    intervals : int
        ``N``.
    share : float or ndarray, shape (N,)
        Share of each limit imposed at the sites (per step, if an array).
    sites : tuple of float
        Where in each step (share of it) the limits are imposed.
    grading : float
        The steps at both ends over the mean step (1: equal steps); between, they grow smoothly.
    guess : ZSpline, optional
        Where IPOPT starts (taken at the knots), solved with :data:`WARM_OPTIONS`: an earlier solution on
        the same segment, or a rough law of it. Without one it starts from :meth:`warm_start`'s ramp.
    """

    geometry: Geometry
    start: float
    stop: float
    limits: Limits
    intervals: int
    share: float | FloatArray = NLP_SHARE
    sites: tuple[float, ...] = SITE_SHARES
    grading: float = 1.0
    guess: ZSpline | None = None

    @classmethod
    def along(cls, scenario: Scenario, curve: SmoothCurve, start: float, stop: float, limits: Limits) -> SegmentNlp:
        """Both arms along a smoothed curve from ``u = start`` to ``stop`` (s of the chosen law's time), one step
        per :data:`STEP_PER_INTERVAL` of it."""
        steps = int(np.clip(np.ceil((stop - start) / STEP_PER_INTERVAL), MIN_INTERVALS, MAX_INTERVALS))
        return cls(lambda u: combined_derivatives(scenario, curve, u)[1:], start, stop, limits, steps)

    def _geometry(self, u: FloatArray) -> tuple[FloatArray, ...]:
        """``dQ/du``, ``d2Q/du2``, ``d3Q/du3`` at ``u`` (each (n, dof)), one-sided at the segment's ends."""
        return self.geometry(np.clip(u, self.start + 1e-9, self.stop - 1e-9))

    def knots(self) -> FloatArray:
        """The ``N + 1`` step ends in ``u``, graded toward both rests by :attr:`grading`."""
        x = np.linspace(0.0, 1.0, self.intervals + 1)
        graded = x - (1.0 - self.grading) * np.sin(2.0 * np.pi * x) / (2.0 * np.pi)
        knots: FloatArray = self.start + (self.stop - self.start) * graded
        knots[[0, -1]] = self.start, self.stop
        return knots

    def warm_start(self) -> FloatArray:
        """``(z, z')`` at the knots: the :attr:`guess` where there is one, else the chosen law along the segment
        (``du/dt`` constant, slowed to ``z = 1/2``), eased from and to rest over :data:`RAMP_SHARE` of it each."""
        knots = self.knots()
        if self.guess is not None:
            return np.concatenate(self.guess.at(knots))
        x = (knots - self.start) / (self.stop - self.start)
        ramp = np.minimum(np.minimum(x, 1.0 - x) / RAMP_SHARE, 1.0)
        z = 0.5 * ramp
        return np.concatenate([z, np.gradient(z, knots)])

    def solve(self) -> tuple[HermiteLaw, dict]:
        """One IPOPT solve from :meth:`warm_start`: the law and the solver's figures (:meth:`solve_spline`)."""
        spline, figures = self.solve_spline()
        return spline.law(), figures

    def solve_spline(self) -> tuple[ZSpline, dict]:
        """One IPOPT solve from :meth:`warm_start`: the spline ``z(u)`` and the solver's figures.

        Raises
        ------
        PlanningError
            IPOPT found no solution.
        """
        n, span = self.intervals, self.stop - self.start
        knots = self.knots()
        h = np.diff(knots)
        scaled = [self._scaled_geometry(knots[:-1] + share * h) for share in self.sites]
        dof = scaled[0].shape[2]
        lbx = np.concatenate([np.zeros(n + 1), np.full(n + 1, -np.inf)])
        ubx = np.full(2 * (n + 1), np.inf)
        ubx[0] = ubx[n] = 0.0
        # A rest is left and reached at a finite slope of z: a zero slope would take infinite time.
        lbx[n + 1], ubx[-1] = MIN_SLOPE / span, -MIN_SLOPE / span
        # Rows site by site (share-major over the steps), each site's velocities, accelerations, then jerks.
        bound = row_shares(self.share, n, dof, self.sites) ** np.repeat([1.5, 3.0, 1.0], dof)
        bound = bound.ravel()[kept_rows(n, dof, self.sites).T.ravel()]
        parameters = np.concatenate([h, *(block.transpose(1, 2, 0).ravel() for block in scaled)])
        x0 = self.warm_start()
        solver = _segment_solver(n, dof, self.sites, self.guess is not None)
        started = time.perf_counter()
        result = solver(
            x0=np.clip(x0, lbx, ubx),
            p=parameters,
            lbx=lbx,
            ubx=ubx,
            lbg=np.concatenate([np.zeros(n), -bound]),
            ubg=np.concatenate([np.zeros(n), bound]),
        )
        raise_if_interrupted()
        stats = solver.stats()
        figures = {
            "success": bool(stats["success"]),
            "status": stats["return_status"],
            "iterations": int(stats["iter_count"]),
            "seconds": round(time.perf_counter() - started, 3),
        }
        if not stats["success"]:
            raise PlanningError(
                f"IPOPT could not time the segment u in [{self.start:.4g}, {self.stop:.4g}]: {stats['return_status']}"
            )
        solution = np.asarray(result["x"]).ravel()
        z, slope = solution[: n + 1], solution[n + 1 :]
        if _lowest_inside(knots, z, slope) <= 0.0:
            raise PlanningError(f"IPOPT's law on the segment u in [{self.start:.4g}, {self.stop:.4g}] stops inside it")
        return ZSpline(knots, z, slope), figures

    def _scaled_geometry(self, where: FloatArray) -> FloatArray:
        """The rows' coefficients at ``where`` (m,), shape (6, m, dof): ``|Q1|^1.5 / v^1.5``, ``Q1 / a``,
        ``Q2 / a``, ``Q1 / j``, ``Q2 / j``, ``Q3 / j`` (``v``, ``a``, ``j`` the limits)."""
        q1, q2, q3 = self._geometry(where)
        v, a, j = self.limits.velocity, self.limits.acceleration, self.limits.jerk
        return np.stack([np.abs(q1) ** 1.5 / v**1.5, q1 / a, q2 / a, q1 / j, q2 / j, q3 / j])


@dataclass(frozen=True)
class ZSpline:
    """A segment's solution: the C1 quadratic spline ``z = (du/dt)^(3/2)`` by its values and slopes at its knots.

    Attributes
    ----------
    knots, z, slope : ndarray, shape (N + 1,)
        Step ends in ``u``; ``z`` and ``dz/du`` there.
    """

    knots: FloatArray
    z: FloatArray
    slope: FloatArray

    @classmethod
    def of_law(cls, law: TimeLaw, knots: FloatArray) -> ZSpline:
        """A start for a segment's solve: an acceleration-limited law of it (``x`` its ``u``), slowed by
        :data:`ROUGH_SLOWDOWN`, at ``knots`` (between the law's knots ``(du/dt)^2`` is linear in ``u``)."""
        rate = np.sqrt(np.maximum(np.interp(knots, law.x, law.v**2), 0.0)) / ROUGH_SLOWDOWN
        z = rate**1.5
        z[[0, -1]] = 0.0
        return cls(knots, z, np.gradient(z, knots))

    @property
    def curvature(self) -> FloatArray:
        """``d2z/du2`` on each step, shape (N,)."""
        return np.diff(self.slope) / np.diff(self.knots)

    def at(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``z`` and ``dz/du`` at ``u`` (shape (m,)) within the knots."""
        return _spline(self.knots, self.z, self.slope, self.curvature, np.asarray(u, dtype=float))

    def law(self) -> HermiteLaw:
        """The time law of the spline: exact ``u``, ``du/dt``, ``d2u/dt2`` at :data:`SUBNODES` nodes per step, their
        times integrated by Gauss-Legendre (``u - u0 = r^3`` at a rest, where ``dt/du`` is singular)."""
        knots, z, slope, curvature = self.knots, self.z, self.slope, self.curvature
        h = np.diff(knots)
        fine = np.linspace(0.0, 1.0, SUBNODES + 1)[:-1]
        u = np.concatenate([(knots[:-1, None] + h[:, None] * fine[None, :]).ravel(), knots[-1:]])
        zu, yu = _spline(knots, z, slope, curvature, u)
        zu = np.maximum(zu, 0.0)
        zu[0] = zu[-1] = 0.0
        steps = _step_times(knots, z, slope, curvature, u)
        return HermiteLaw(np.concatenate([[0.0], np.cumsum(steps)]), u, np.cbrt(zu) ** 2, 2.0 / 3.0 * yu * np.cbrt(zu))


@functools.lru_cache(maxsize=16)
def _segment_solver(n: int, dof: int, shares: tuple[float, ...], warm: bool) -> ca.Function:
    """The IPOPT solver of a segment on ``n`` steps of a ``dof``-joint path, built once per process
    (``warm``: with :data:`WARM_OPTIONS`, for a start near the optimum).

    Its parameters are the steps ``h`` (N,) and the rows' coefficients at every
    site (each step's ``shares``; :meth:`SegmentNlp._scaled_geometry`),
    so one solver serves every segment of that size. A site's rows depend only
    on its ``(z, z', z'')``, linear in the variables, and its coefficients:
    the derivatives are assembled from one site's (:class:`SiteRows`), which
    keeps building and evaluating them cheap.
    """
    count, width = len(shares) * n, 6 * dof
    x, p = ca.SX.sym("x", 2 * (n + 1)), ca.SX.sym("p", n + width * count)
    h = p[:n]
    z, y = x[: n + 1], x[n + 1 :]
    e = (y[1:] - y[:-1]) / h
    coordinates = []
    for share in shares:
        d = share * h
        coordinates.append(ca.horzcat(z[:-1] + y[:-1] * d + e * d**2 / 2, y[:-1] + e * d, e).T)
    sites = ca.vertcat(ca.horzcat(*coordinates), ca.reshape(p[n:], width, count))
    zm = z[:-1] + y[:-1] * h / 2 + e * h**2 / 8
    # Time by the midpoint rule: a surrogate; the law's duration is integrated exactly afterwards.
    objective = ca.sum1(h * ca.fmax(zm, 1e-12) ** (-2.0 / 3.0))  # fmax: iterates may dip below 0
    rows = SiteRows(_site(dof), _no_lookups(3 + width, count))
    continuity = z[1:] - z[:-1] - (y[:-1] + y[1:]) * h / 2
    problem, functions = rows.problem(x, p, objective, continuity, sites, kept_rows(n, dof, shares))
    options: dict[str, Any] = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.max_iter": 1000,
        "ipopt.tol": NLP_TOLERANCE,
        # The ramp start is far from the optimum: the adaptive barrier update needs half the iterations.
        "ipopt.mu_strategy": "adaptive",
        **functions,
    }
    if warm:
        options.update(WARM_OPTIONS)
    return ca.nlpsol("jerk_segment", "ipopt", problem, options)


def row_shares(share: float | FloatArray, n: int, dof: int, sites: tuple[float, ...]) -> FloatArray:
    """The share of its limit each row keeps, shape (len(sites), n, 3 dof), as the NLP's sites and rows.

    Each step's rows keep its own share; where the end rows are left out
    (:func:`kept_rows`), a step start's velocity and acceleration rows stand
    for the step before too, and keep the lesser of the two shares.
    """
    per_step = np.broadcast_to(np.asarray(share, dtype=float), (n,))
    shares = np.repeat(np.tile(per_step, (len(sites), 1))[:, :, None], 3 * dof, axis=2)
    if 0.0 in sites and 1.0 in sites:
        before = np.concatenate([per_step[:1], per_step[:-1]])
        shares[sites.index(0.0), :, : 2 * dof] = np.minimum(per_step, before)[:, None]
    return shares


def kept_rows(n: int, dof: int, shares: tuple[float, ...]) -> np.ndarray:
    """The rows imposed at each site, shape (3 dof, len(shares) n): share-major over the steps, as the NLP's sites.

    With sites at both ends of every step, a step's end is the next step's
    start: ``z`` and ``z'`` are continuous there, so its velocity and
    acceleration rows, which depend on them alone, are imposed once (the last
    step's end is a rest, where they vanish), with the lesser of the two
    steps' shares (:func:`row_shares`). The jerk rows take each step's own
    ``z''`` and stay on both sides.
    """
    keep = np.ones((3 * dof, len(shares) * n), dtype=bool)
    if 0.0 in shares and 1.0 in shares:
        end = shares.index(1.0)
        keep[: 2 * dof, end * n : (end + 1) * n] = False
    return keep


def _site(dof: int) -> Site:
    """One site's rows: each joint's velocity (as ``|Q1|^(3/2) z``), acceleration (cubed) and jerk over its limit.

    Coordinates ``(z, z', z'', c)``, ``c`` the site's coefficients (6, dof) as
    :meth:`SegmentNlp._scaled_geometry`'s, column by column; the bounds are
    set per solve (the share of the limits).
    """
    coordinates, reference, data = ca.SX.sym("z", 3 + 6 * dof), ca.SX.sym("z_ref", 3 + 6 * dof), ca.SX.sym("data")
    z, y, e = coordinates[0], coordinates[1], coordinates[2]
    c = ca.reshape(coordinates[3:], 6, dof)
    speed, a1, a2, j1, j2, j3 = (c[k, :] for k in range(6))
    accel = z * (a2 * z + (2.0 / 3.0) * a1 * y) ** 3
    jerk = j3 * z**2 + 2.0 * j2 * z * y + j1 * ((2.0 / 3.0) * z * e + (2.0 / 9.0) * y**2)
    rows = ca.Function("site_rows", [coordinates, reference, data], [ca.vertcat((speed * z).T, accel.T, jerk.T)])
    return Site(rows, np.full(3 * dof, -1.0), np.full(3 * dof, 1.0), ())


def _no_lookups(height: int, count: int) -> tuple[ca.Function, ...]:
    """The sites look nothing up: their coefficients are coordinates of their own."""
    sites = ca.MX.sym("Z", height, count)
    nothing = ca.Function("lookups", [sites], [ca.MX.zeros(1, count)])
    return nothing, nothing, nothing


def _lowest_inside(knots: FloatArray, z: FloatArray, slope: FloatArray) -> float:
    """Least value of the spline ``z`` strictly inside the segment (its ends are rests, ``z = 0``)."""
    h, curvature = np.diff(knots), np.diff(slope) / np.diff(knots)
    with np.errstate(divide="ignore", invalid="ignore"):
        turning = np.where(curvature != 0.0, -slope[:-1] / curvature, -1.0)
    inside = (turning > 0.0) & (turning < h)
    at_turning = z[:-1] + slope[:-1] * turning + curvature * turning**2 / 2
    lowest = np.min(np.where(inside, at_turning, np.inf))
    return float(min(lowest, np.min(z[1:-1], initial=np.inf)))


def _spline(knots: FloatArray, z: FloatArray, slope: FloatArray, curvature: FloatArray, u: FloatArray):
    """The quadratic spline ``z`` and its slope at ``u``."""
    k = np.clip(np.searchsorted(knots, u, side="right") - 1, 0, len(knots) - 2)
    d = u - knots[k]
    return z[k] + slope[k] * d + curvature[k] * d**2 / 2, slope[k] + curvature[k] * d


def _step_times(
    knots: FloatArray, z: FloatArray, slope: FloatArray, curvature: FloatArray, u: FloatArray
) -> FloatArray:
    """``int z^(-2/3) du`` over each interval of the nodes ``u`` (m + 1,), s, shape (m,).

    Gauss-Legendre on each; on the first and last, which end at a rest
    (``z = 0``), ``u = end +- width r^3`` makes the integrand regular.
    """
    r, w = _GAUSS
    lo, width = u[:-1, None], np.diff(u)[:, None]
    points, jacobian = lo + width * r, np.broadcast_to(width, (len(width), len(r))).copy()
    points[0], jacobian[0] = u[0] + width[0] * r**3, 3.0 * width[0] * r**2
    points[-1], jacobian[-1] = u[-1] - width[-1] * r**3, 3.0 * width[-1] * r**2
    zu = np.maximum(_spline(knots, z, slope, curvature, points.ravel())[0].reshape(points.shape), 1e-300)
    return np.sum(w * jacobian / np.cbrt(zu) ** 2, axis=1)
