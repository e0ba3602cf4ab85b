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

import itertools
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ....chart.scenario import Scenario
from ....chart.types import FloatArray
from ....errors import PlanningError, raise_if_interrupted
from ...model.motion import joint_limits
from .curve import HermiteLaw, SmoothCurve, combined_derivatives

#: Without a ``jerk_limit`` in the scenario, ``--smooth`` limits each joint's jerk to its acceleration limit over
#: this ramp time, s: the acceleration may go from zero to its limit in 50 ms.
RAMP_TIME = 0.05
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
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(GAUSS_NODES)
#: The rule's nodes and weights on [0, 1], built once (every step of every law uses them).
_GAUSS = ((_NODES + 1.0) / 2.0, _WEIGHTS / 2.0)


@dataclass(frozen=True)
class Limits:
    """Joint limits of the four joints, each shape (4,): rad/s, rad/s^2, rad/s^3."""

    velocity: FloatArray
    acceleration: FloatArray
    jerk: FloatArray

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


@dataclass
class SegmentNlp:
    """The minimum-time jerk-limited law of ``u`` from rest at ``start`` to rest at ``stop``.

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
    scenario : Scenario
    curve : SmoothCurve
    start, stop : float
        The segment's ends in ``u``, s.
    limits : Limits
    """

    scenario: Scenario
    curve: SmoothCurve
    start: float
    stop: float
    limits: Limits
    intervals: int = field(init=False)

    def __post_init__(self) -> None:
        span = self.stop - self.start
        self.intervals = int(np.clip(np.ceil(span / STEP_PER_INTERVAL), MIN_INTERVALS, MAX_INTERVALS))

    def _geometry(self, u: FloatArray) -> tuple[FloatArray, ...]:
        """``dQ/du``, ``d2Q/du2``, ``d3Q/du3`` at ``u`` (each (n, 4)), one-sided at the segment's ends."""
        inner = np.clip(u, self.start + 1e-9, self.stop - 1e-9)
        return combined_derivatives(self.scenario, self.curve, inner)[1:]

    def warm_start(self) -> FloatArray:
        """The chosen law along the segment (``du/dt`` constant, slowed to ``z = 1/2``), eased from and to rest
        over :data:`RAMP_SHARE` of it each: ``(z, z')`` at the knots."""
        n, span = self.intervals, self.stop - self.start
        x = np.linspace(0.0, 1.0, n + 1)
        ramp = np.minimum(np.minimum(x, 1.0 - x) / RAMP_SHARE, 1.0)
        z = 0.5 * ramp
        return np.concatenate([z, np.gradient(z, x * span)])

    def solve(self) -> tuple[HermiteLaw, dict]:
        """One IPOPT solve: the law and the solver's figures.

        Raises
        ------
        PlanningError
            IPOPT found no solution.
        """
        n, span = self.intervals, self.stop - self.start
        h = span / n
        knots: FloatArray = self.start + h * np.arange(n + 1, dtype=float)
        x = ca.SX.sym("x", 2 * (n + 1))
        z, y = x[: n + 1], x[n + 1 :]
        e = (y[1:] - y[:-1]) / h
        zm, ym = z[:-1] + y[:-1] * h / 2 + e * h**2 / 8, y[:-1] + e * h / 2
        g, lbg, ubg = [z[1:] - z[:-1] - (y[:-1] + y[1:]) * h / 2], [np.zeros(n)], [np.zeros(n)]
        for where, zz, yy in ((knots[:-1], z[:-1], y[:-1]), (knots[1:], z[1:], y[1:]), (knots[:-1] + h / 2, zm, ym)):
            rows = self._bounded(where, zz, yy, e)
            for expr, bound in rows:
                g.append(ca.vec(expr))
                lbg.append(np.full(expr.numel(), -bound))
                ubg.append(np.full(expr.numel(), bound))
        # Time by the midpoint rule: a surrogate; the law's duration is integrated exactly afterwards.
        objective = h * ca.sum1(ca.fmax(zm, 1e-12) ** (-2.0 / 3.0))  # fmax: iterates may dip below 0
        lbx = np.concatenate([np.zeros(n + 1), np.full(n + 1, -np.inf)])
        ubx = np.full(2 * (n + 1), np.inf)
        ubx[0] = ubx[n] = 0.0
        # A rest is left and reached at a finite slope of z: a zero slope would take infinite time.
        lbx[n + 1], ubx[-1] = MIN_SLOPE / span, -MIN_SLOPE / span
        options: dict[str, Any] = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": 1000,
        }
        solver = ca.nlpsol("jerk_segment", "ipopt", {"x": x, "f": objective, "g": ca.vertcat(*g)}, options)
        started = time.perf_counter()
        result = solver(x0=self.warm_start(), lbx=lbx, ubx=ubx, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg))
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
        return self.law(knots, solution[: n + 1], solution[n + 1 :]), figures

    def _bounded(self, where: FloatArray, z, y, e) -> list[tuple]:
        """Joint velocity (as ``|Q1|^(3/2) z``), acceleration (cubed) and jerk over their limits at ``where``,
        each with its bound (a share :data:`NLP_SHARE` of the limit)."""
        q1, q2, q3 = (ca.DM(part) for part in self._geometry(where))
        zr, yr, er = (ca.repmat(v, 1, 4) for v in (z, y, e))

        def per_limit(limit: FloatArray, power: float):
            return ca.repmat(ca.DM(limit).T ** power, len(where), 1)

        velocity = ca.fabs(q1) ** 1.5 * zr / per_limit(self.limits.velocity, 1.5)
        accel = zr * (q2 * zr + (2.0 / 3.0) * q1 * yr) ** 3 / per_limit(self.limits.acceleration, 3)
        jerk = q3 * zr**2 + 2.0 * q2 * zr * yr + q1 * ((2.0 / 3.0) * zr * er + (2.0 / 9.0) * yr**2)
        return [(velocity, NLP_SHARE**1.5), (accel, NLP_SHARE**3), (jerk / per_limit(self.limits.jerk, 1), NLP_SHARE)]

    @staticmethod
    def law(knots: FloatArray, z: FloatArray, slope: FloatArray) -> HermiteLaw:
        """The time law of the spline ``z(u)``: exact ``u``, ``du/dt``, ``d2u/dt2`` at :data:`SUBNODES` nodes per
        step, their times integrated by Gauss-Legendre (``u - u0 = r^3`` at a rest, where ``dt/du`` is singular)."""
        h = knots[1] - knots[0]
        curvature = np.diff(slope) / h
        fine = np.linspace(0.0, 1.0, SUBNODES + 1)[:-1]
        u = np.concatenate([(knots[:-1, None] + h * fine[None, :]).ravel(), knots[-1:]])
        zu, yu = _spline(knots, z, slope, curvature, u)
        zu = np.maximum(zu, 0.0)
        zu[0] = zu[-1] = 0.0
        steps = [
            _step_time(knots, z, slope, curvature, lo, hi, rest=(k == 0, k == len(u) - 2))
            for k, (lo, hi) in enumerate(itertools.pairwise(u))
        ]
        return HermiteLaw(np.concatenate([[0.0], np.cumsum(steps)]), u, np.cbrt(zu) ** 2, 2.0 / 3.0 * yu * np.cbrt(zu))


def _spline(knots: FloatArray, z: FloatArray, slope: FloatArray, curvature: FloatArray, u: FloatArray):
    """The quadratic spline ``z`` and its slope at ``u``."""
    k = np.clip(np.searchsorted(knots, u, side="right") - 1, 0, len(knots) - 2)
    d = u - knots[k]
    return z[k] + slope[k] * d + curvature[k] * d**2 / 2, slope[k] + curvature[k] * d


def _step_time(
    knots: FloatArray,
    z: FloatArray,
    slope: FloatArray,
    curvature: FloatArray,
    lo: float,
    hi: float,
    rest: tuple[bool, bool],
) -> float:
    """``int z^(-2/3) du`` from ``lo`` to ``hi``, s; at a rest end (``z = 0``) ``u = end +- (hi - lo) r^3`` makes
    the integrand regular."""
    r, w = _GAUSS
    width = hi - lo
    if rest[0]:
        u, jacobian = lo + width * r**3, 3.0 * width * r**2
    elif rest[1]:
        u, jacobian = hi - width * r**3, 3.0 * width * r**2
    else:
        u, jacobian = lo + width * r, np.full_like(r, width)
    zu = np.maximum(_spline(knots, z, slope, curvature, u)[0], 1e-300)
    return float(np.sum(w * jacobian / np.cbrt(zu) ** 2))
