"""Jerk-limited re-timing of the chosen coordination (``jerk_limit`` in the scenario, ``--smooth``).

The chosen schedule is time-optimal with bang-bang accelerations: its joint
jerk is unbounded. This module turns it into a motion whose joint jerk stays
within a limit, in three steps.

1. **A curve of the chart smooth enough to be followed with bounded jerk.**
   The chosen schedule's chart curve is only C1 (its knots, the corners where
   one arm starts while the other moves), and any motion that passes a jump
   of curvature at speed jumps in acceleration. The curve is replaced by the
   uniform quintic B-spline whose coefficients are the schedule's own
   ``s_i(t)`` every ``W`` seconds (Schoenberg's variation-diminishing
   spline, :class:`SmoothCurve`): C4, monotone in both arms wherever the
   schedule is, exactly at rest at both ends, and within about ``W^2 |s''| / 4``
   of the schedule. Its parameter ``u`` is the schedule's own time shifted by
   ``2 W``, so ``u(t) = t`` is the chosen law itself along the smoothed curve.
2. **Rests where a path forbids passing at speed.** Where a designated path
   turns a sharp corner the tangent jumps, and where a blend meets a segment
   the curvature jumps: a bounded-jerk motion passes either only at rest with
   zero acceleration. The smoothed curve is cut there into segments timed
   each from rest to rest.
3. **A minimum-time jerk-limited time law along each segment** (CasADi,
   IPOPT, :class:`SegmentNlp`): in the path parameter ``u``, the variable
   ``z = (du/dt)^(3/2)`` as a C1 quadratic spline on ``N`` equal steps. The
   joint jerk, by the chain rule through ``q(s(u))`` to third order, is then
   a polynomial in ``(z, z', z'')``, and a rest with zero acceleration is
   ``z = 0`` at a finite slope; a spline of ``udot^2`` would have to follow
   ``(u - u0)^(4/3)`` out of a rest, and a time-domain formulation moves its
   knots along the path, so its geometry must be re-linearized round after
   round (tried: it oscillates). Joint velocities, accelerations and jerks
   are bounded at every knot and every step's midpoint. The warm start is
   the chosen law along the smoothed curve (``du/dt`` constant, slowed to
   ``z = 1/2``), eased from and to each rest; the time law is then integrated
   exactly (:class:`HermiteLaw`).

The result is verified like any schedule (velocities, accelerations and the
clearance densely on the continuous motion, then the samples), its exact joint
jerk at :data:`~coordchart.schedule.verify.MOTION_CHECK_RATE` and the third differences of
its samples against the jerk limit (:func:`~.verify.jerk_ratio`). A
motion that exceeds a limit between the checked points is slowed uniformly by
the measured ratio; a smoothed curve that loses the clearance is built again
with a smaller ``W`` (:data:`SMOOTHING_WIDTHS`), and then from the next
fastest verified schedule.

No library does this: toppra bounds velocity and acceleration only (its
maintainers say jerk is out of reach, hungpham2511/toppra#133), ruckig and
TrajectoryLimiters.jl time point-to-point or waypoint motions in joint space,
not a given path, and stopp interpolates joint waypoints.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field, replace
from math import comb
from typing import Any

import casadi as ca
import numpy as np
from coordchart.chart.errors import PlanningError
from coordchart.chart.paths import JointPath
from coordchart.chart.scenario import Scenario
from coordchart.chart.types import FloatArray
from coordchart.schedule.motion import Motion, joint_limits
from coordchart.schedule.result import Candidate
from coordchart.schedule.verify import MOTION_CHECK_RATE, MOTION_CHECK_SAMPLES, jerk_ratio

#: Without a ``jerk_limit`` in the scenario, ``--smooth`` limits each joint's jerk to its acceleration limit over
#: this ramp time, s: the acceleration may go from zero to its limit in 50 ms.
RAMP_TIME = 0.05
#: Knot spacings ``W`` of the smoothed curve tried, s of the chosen law's time, widest (smoothest) first.
SMOOTHING_WIDTHS = (0.02, 0.01, 0.005)
#: Time steps of a segment's law: one per this much of the chosen law's time, within the bounds below.
STEP_PER_INTERVAL = 0.006
MIN_INTERVALS, MAX_INTERVALS = 40, 200
#: Step in ``s`` of the central difference giving ``d3q/ds3`` from the exact ``d2q/ds2``.
DERIVATIVE_STEP = 1e-4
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
#: Quintic B-spline degree (C4: the joint jerk is continuous, its derivative bounded).
DEGREE = 5


def _pieces() -> FloatArray:
    """Coefficients of the cardinal quintic B-spline on each unit piece, shape (6, 6): ``[m, p]`` of ``t**p``."""
    table = np.zeros((DEGREE + 1, DEGREE + 1))
    for m in range(DEGREE + 1):
        poly = np.polynomial.Polynomial([0.0])
        for i in range(m + 1):
            poly = poly + (-1) ** i * comb(DEGREE + 1, i) * np.polynomial.Polynomial([m - i, 1.0]) ** DEGREE
        table[m] = np.asarray(poly.coef, dtype=float) / 120.0
    return table


PIECES = _pieces()


@dataclass(frozen=True)
class SmoothCurve:
    """A monotone C4 coordination curve: a uniform quintic B-spline of ``(s1, s2)`` in ``u``.

    Parameters
    ----------
    coefficients : ndarray, shape (K, 2)
        B-spline coefficients, non-decreasing from five zeros to five ones.
    width : float
        Knot spacing ``W``, s of ``u``.
    """

    coefficients: FloatArray
    width: float

    @classmethod
    def of(cls, motion: Motion, width: float) -> SmoothCurve:
        """Schoenberg's spline of a schedule: coefficients ``s(j W)``, ``W`` the nearest divisor of its duration."""
        steps = max(int(np.ceil(motion.duration / width)), 1)
        width = motion.duration / steps
        s = motion.progress(np.arange(steps + 1, dtype=float) * width)[0]
        s[0], s[-1] = 0.0, 1.0
        s = np.maximum.accumulate(np.clip(s, 0.0, 1.0), axis=0)
        padded = np.concatenate([np.zeros((DEGREE, 2)), s, np.ones((DEGREE, 2))])
        return cls(padded, width)

    @property
    def end(self) -> float:
        """Last ``u``, where both arms rest at s = 1 (``T + 4 W``), s."""
        return (len(self.coefficients) - DEGREE - 2) * self.width

    def derivatives(self, u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``s`` and its first three derivatives in ``u`` at ``u`` (shape (n,)), each shape (n, 2)."""
        x = np.clip(np.asarray(u, dtype=float), 0.0, self.end) / self.width + DEGREE + 1
        first = np.clip(np.floor(x).astype(int), DEGREE + 1, len(self.coefficients) - 2)
        t = x - first
        # Offsets from the piece's first coefficient: exactly zero derivatives where all are equal (rests).
        base = self.coefficients[first - DEGREE]
        active = np.stack([self.coefficients[first - m] - base for m in range(DEGREE + 1)], axis=1)
        out = []
        for order in range(4):
            basis = np.stack([_piece_value(PIECES[m], t, order) for m in range(DEGREE + 1)], axis=1)
            value = np.einsum("nm,nmi->ni", basis, active) / self.width**order
            out.append(np.clip(value + base, 0.0, 1.0) if order == 0 else value)
        at_end = np.asarray(u) >= self.end
        out[0][at_end] = 1.0
        return out[0], out[1], out[2], out[3]

    def first_reach(self, arm: int, level: float) -> float:
        """Least ``u`` where ``s_arm`` reaches ``level`` (bisection on the monotone spline), s."""
        lo, hi = 0.0, self.end
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.derivatives(np.array([mid]))[0][0, arm] < level else (lo, mid)
        return hi


def _piece_value(coef: FloatArray, t: FloatArray, order: int) -> FloatArray:
    """A piece polynomial's ``order``-th derivative at ``t`` (Horner)."""
    poly = np.polynomial.polynomial.polyder(coef, order) if order else coef
    return np.asarray(np.polynomial.polynomial.polyval(t, poly), dtype=float)


def joint_path_derivatives(robot: JointPath, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``q(s)`` and its first three derivatives in ``s`` (each shape (n, 2)).

    The third is the central difference of the exact second (error about
    ``h^2 q^(5) / 6``), one-sided where a piece joint or an end lies within the
    stencil, so it never differences across a jump of curvature.
    """
    q, dq, ddq = robot.evaluate(s)
    h = DERIVATIVE_STEP
    breaks = np.concatenate([[0.0], robot.path.joints, [1.0]])
    k = np.clip(np.searchsorted(breaks, s, side="right") - 1, 0, len(breaks) - 2)
    lo, hi = breaks[k], breaks[k + 1]
    forward, backward = s - h < lo, s + h > hi
    centre = np.where(forward, s + h, np.where(backward, s - h, s))
    # Nudged off the piece ends so the evaluation stays on this piece.
    points = np.clip(centre[:, None] + h * np.array([-1.0, 0.0, 1.0]), lo[:, None] + 1e-12, hi[:, None] - 1e-12)
    curvature = robot.evaluate(points.ravel())[2].reshape(len(s), 3, 2)
    central = (curvature[:, 2] - curvature[:, 0]) / (2.0 * h)
    slope2 = (curvature[:, 2] - 2.0 * curvature[:, 1] + curvature[:, 0]) / h**2
    shift = (s - centre)[:, None]
    return q, dq, ddq, central + slope2 * shift


def combined_derivatives(
    scenario: Scenario, curve: SmoothCurve, u: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The four-joint path ``Q(u) = q(s(u))`` and its first three derivatives in ``u``, each shape (n, 4)."""
    s, s1, s2, s3 = curve.derivatives(u)
    parts = []
    for i, robot in enumerate(scenario.robots):
        q, dq, ddq, dddq = joint_path_derivatives(robot, s[:, i])
        a, b, c = s1[:, i : i + 1], s2[:, i : i + 1], s3[:, i : i + 1]
        parts.append((q, dq * a, ddq * a**2 + dq * b, dddq * a**3 + 3.0 * ddq * a * b + dq * c))
    return tuple(np.hstack([p[k] for p in parts]) for k in range(4))  # type: ignore[return-value]


def _hermite_basis() -> FloatArray:
    """Quintic Hermite basis on [0, 1] (rows: value 0, slope 0, curvature 0, value 1, slope 1, curvature 1)."""
    return np.array(
        [
            [1, 0, 0, -10, 15, -6],
            [0, 1, 0, -6, 8, -3],
            [0, 0, 0.5, -1.5, 1.5, -0.5],
            [0, 0, 0, 10, -15, 6],
            [0, 0, 0, -4, 7, -3],
            [0, 0, 0, 0.5, -1, 0.5],
        ],
        dtype=float,
    )


HERMITE = _hermite_basis()


@dataclass(frozen=True)
class HermiteLaw:
    """A time law ``u(t)``: the quintic Hermite interpolant (C2) of exact ``u``, ``du/dt``, ``d2u/dt2`` at nodes.

    Parameters
    ----------
    t : ndarray, shape (m + 1,)
        Node times, s, increasing from 0.
    u, v, a : ndarray, shape (m + 1,)
        ``u``, ``du/dt`` and ``d2u/dt2`` at the nodes.
    """

    t: FloatArray
    u: FloatArray
    v: FloatArray
    a: FloatArray

    @property
    def end(self) -> float:
        """Duration, s."""
        return float(self.t[-1])

    def scaled(self, factor: float) -> HermiteLaw:
        """Slowed uniformly by ``factor`` about t = 0."""
        return HermiteLaw(self.t * factor, self.u, self.v / factor, self.a / factor**2)

    def evaluate(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``u`` and its first three time derivatives at ``times`` (clamped: at rest outside the law)."""
        times = np.asarray(times, dtype=float)
        k = np.clip(np.searchsorted(self.t, times, side="right") - 1, 0, len(self.t) - 2)
        h = self.t[k + 1] - self.t[k]
        tau = np.clip((times - self.t[k]) / h, 0.0, 1.0)
        data = np.stack(
            [self.u[k], h * self.v[k], h**2 * self.a[k], self.u[k + 1], h * self.v[k + 1], h**2 * self.a[k + 1]],
            axis=1,
        )
        out = []
        for order in range(4):
            basis = np.stack([_piece_value(row, tau, order) for row in HERMITE], axis=1)
            out.append(np.einsum("nm,nm->n", basis, data) / h**order)
        before, after = times <= self.t[0], times >= self.t[-1]
        u = np.where(before, self.u[0], np.where(after, self.u[-1], out[0]))
        rest = before | after
        return u, np.where(rest, 0.0, out[1]), np.where(rest, 0.0, out[2]), np.where(rest, 0.0, out[3])

    def then(self, other: HermiteLaw) -> HermiteLaw:
        """This law followed by ``other`` (both at rest where they meet)."""
        return HermiteLaw(
            np.concatenate([self.t, other.t[1:] + self.end]),
            np.concatenate([self.u, other.u[1:]]),
            np.concatenate([self.v, other.v[1:]]),
            np.concatenate([self.a, other.a[1:]]),
        )


@dataclass(frozen=True)
class RetimedMotion:
    """Both arms along a :class:`SmoothCurve`, timed by a :class:`HermiteLaw` (a :data:`~.motion.Motion`)."""

    curve: SmoothCurve
    law: HermiteLaw

    @property
    def duration(self) -> float:
        """Time until both arms rest at ``s = 1``, s."""
        return self.law.end

    def progress(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s``, ``ds/dt``, ``d2s/dt2`` at ``times`` (shape (n,)), each shape (n, 2)."""
        u, v, a, _ = self.law.evaluate(times)
        s, s1, s2, _ = self.curve.derivatives(u)
        return s, s1 * v[:, None], s2 * v[:, None] ** 2 + s1 * a[:, None]

    def knot_times(self) -> FloatArray:
        """The law's node times, s (its ``d2s/dt2`` is continuous; between nodes it is smooth)."""
        return self.law.t

    def scaled(self, factor: float) -> RetimedMotion:
        """Slowed uniformly by ``factor`` about t = 0."""
        return RetimedMotion(self.curve, self.law.scaled(factor))

    def joint_rates(self, scenario: Scenario, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Exact joint velocity, acceleration and jerk at ``times``, each shape (n, 4) (rad/s, /s^2, /s^3)."""
        u, v, a, j = self.law.evaluate(times)
        _, q1, q2, q3 = combined_derivatives(scenario, self.curve, u)
        v, a, j = v[:, None], a[:, None], j[:, None]
        return q1 * v, q2 * v**2 + q1 * a, q3 * v**3 + 3.0 * q2 * v * a + q1 * j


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


def rest_points(scenario: Scenario, curve: SmoothCurve) -> FloatArray:
    """``u`` of the segment ends: 0, each place an arm reaches a piece joint of its path, and the end."""
    found = [0.0, curve.end]
    for i, robot in enumerate(scenario.robots):
        found.extend(curve.first_reach(i, float(c)) for c in robot.path.joints)
    points: FloatArray = np.unique(np.clip(found, 0.0, curve.end))
    return points[np.concatenate([[True], np.diff(points) > 1e-9])]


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


@dataclass(frozen=True)
class JerkPlan:
    """A verified jerk-limited schedule and what it cost.

    Parameters
    ----------
    candidate : Candidate
        The jerk-limited schedule, verified and sampled.
    unlimited : Candidate
        The chosen schedule it re-times (no jerk limit).
    limits : ndarray, shape (4,)
        Jerk limits of the four joints, rad/s^3.
    source : str
        Where the limits come from (``"scenario"``, or the default's rule).
    width : float
        Knot spacing of the smoothed curve, s.
    deviation : float
        Largest distance in the chart (units of s) between the smoothed curve and the chosen schedule at the same time.
    rests : int
        Inner rests (path joints passed at rest).
    jerk_ratio : float
        Largest third difference of the exported positions over its limit (:func:`~.verify.jerk_ratio`).
    motion_ratios : tuple of float
        Largest velocity, acceleration and jerk over their limits on the continuous motion, densely.
    solver : list of dict
        IPOPT figures per segment.
    """

    candidate: Candidate
    unlimited: Candidate
    limits: FloatArray
    source: str
    width: float
    deviation: float
    rests: int
    jerk_ratio: float
    motion_ratios: tuple[float, float, float]
    solver: list[dict]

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
            "method": self.candidate.name,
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


def jerk_limited(scenario: Scenario, candidates: tuple[Candidate, ...], dt: float) -> JerkPlan:
    """The fastest verified schedule re-timed within the jerk limits (see the module notes), verified.

    The schedules are tried fastest first, each smoothed with the widths of
    :data:`SMOOTHING_WIDTHS` in turn; a smoothed curve that comes closer than
    the kept margin to the clearance is not timed (a schedule that grazes a
    chart obstacle, as a minimum delay does, loses its clearance when its
    corner is rounded). The cost is reported against the fastest schedule.

    Raises
    ------
    PlanningError
        No smoothed schedule passed verification.
    """
    from coordchart.schedule.solve import kept_margin

    limits = scenario_limits(scenario)
    kept = kept_margin(scenario)
    reasons = []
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
            return replace(plan, unlimited=candidates[0])
    raise PlanningError("no jerk-limited schedule passed verification: " + "; ".join(reasons))


def _plan(scenario: Scenario, unlimited: Candidate, curve: SmoothCurve, limits: Limits, dt: float) -> JerkPlan | str:
    """Time a smoothed curve segment by segment and verify it; the plan, or why it failed."""
    rests = rest_points(scenario, curve)
    law, solver = None, []
    for start, stop in itertools.pairwise(rests):
        piece, figures = SegmentNlp(scenario, curve, float(start), float(stop), limits).solve()
        law = piece if law is None else law.then(piece)
        solver.append(figures)
    assert law is not None
    motion, ratios = _within_limits(scenario, RetimedMotion(curve, law), limits)
    verified = _verified(scenario, unlimited, motion, dt, limits)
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
    from coordchart.schedule.verify import link_surface_distance

    u = np.linspace(0.0, curve.end, max(int(curve.end / 1e-4), 2) + 1)
    s = curve.derivatives(u)[0]
    q = np.hstack([robot.positions(s[:, i]) for i, robot in enumerate(scenario.robots)])
    return float(link_surface_distance(scenario, q).min())


def _within_limits(
    scenario: Scenario, motion: RetimedMotion, limits: Limits
) -> tuple[RetimedMotion, tuple[float, float, float]]:
    """Slow the motion uniformly by the least factor that brings its exact rates within the limits, checked densely.

    A factor ``f`` divides velocities by ``f``, accelerations by ``f^2`` and jerks by ``f^3``.
    """
    count = min(max(int(motion.duration * MOTION_CHECK_RATE), 2), MOTION_CHECK_SAMPLES)
    times = np.linspace(0.0, motion.duration, count + 1)
    ratios = limits.ratios(*motion.joint_rates(scenario, times))
    factor = max(1.0, ratios[0], np.sqrt(ratios[1]), np.cbrt(ratios[2]))
    if factor > 1.0:
        motion = motion.scaled(factor * (1.0 + 1e-9))
        ratios = limits.ratios(*motion.joint_rates(scenario, times * factor * (1.0 + 1e-9)))
    return motion, ratios


def _verified(
    scenario: Scenario, unlimited: Candidate, motion: RetimedMotion, dt: float, limits: Limits
) -> tuple[Candidate, float] | str:
    """The sampled, verified candidate and its third-difference jerk ratio, or why it failed."""
    from coordchart.schedule.solve import realize, short_of_margin

    candidate = realize(scenario, f"jerk-limited {unlimited.name}", motion, dt)
    if isinstance(candidate, str):
        return candidate
    shortfall = short_of_margin(scenario, candidate.verification)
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
    return float(np.max(np.hypot(*(curve.derivatives(u)[0] - original).T)))
