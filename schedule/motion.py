"""Coordinations of the two arms and their sampled joint trajectories.

A coordination tells, for every time, how far each arm has travelled along
its path: ``s_i(t)`` with its first two time derivatives. Two kinds exist:

- :class:`IndependentMotion`: each arm on its own time law (the baselines:
  delays, interlocks, sequences);
- :class:`CurveMotion`: one time law ``sigma(t)`` along a monotone curve
  ``(s1(sigma), s2(sigma))`` of the chart (synchronized, searched and NLP
  schedules), timed by TOPPRA on the combined four-joint path.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Union

import numpy as np
from coordchart.chart.scenario import Scenario
from coordchart.chart.types import FloatArray
from coordchart.schedule.reachability import CONVERGENCE, NO_JOINTS, TimeBound, rest_to_rest_bound, rest_to_rest_law
from coordchart.schedule.timelaw import TimeLaw

if TYPE_CHECKING:
    from coordchart.schedule.jerk import RetimedMotion

#: Below this ``ds/dsigma`` an arm counts as at rest where it passes a sharp corner.
CORNER_SLOPE = 1e-9
#: Progress (units of s) within which an arm of an optimized curve sets off or arrives outright instead of
#: creeping (:func:`settled`).
SETTLE_TOLERANCE = 5e-3
#: Refinement share of the laws along coordination curves: they are candidates, timed to about 0.1 %.
CURVE_CONVERGENCE = 1e-3


@dataclass(frozen=True)
class IndependentMotion:
    """Each arm follows its own time law of ``s``.

    Parameters
    ----------
    laws : tuple of TimeLaw
        ``s1(t)`` and ``s2(t)``; each starts at rest at 0 and ends at rest at 1.
    """

    laws: tuple[TimeLaw, TimeLaw]

    @property
    def duration(self) -> float:
        """Time until both arms rest at ``s = 1``, s."""
        return max(law.end for law in self.laws)

    def progress(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s``, ``ds/dt``, ``d2s/dt2`` at ``times`` (shape (n,)), each shape (n, 2)."""
        parts = [law.evaluate(times) for law in self.laws]
        return tuple(np.stack([p[i] for p in parts], axis=1) for i in range(3))  # type: ignore[return-value]

    def knot_times(self) -> FloatArray:
        """Times where the motion's pieces join, s (between two of them ``d2s/dt2`` is smooth)."""
        return np.concatenate([law.t for law in self.laws])

    def scaled(self, factor: float) -> IndependentMotion:
        """Both arms slowed uniformly by ``factor`` about t = 0."""
        return IndependentMotion((self.laws[0].scaled(factor), self.laws[1].scaled(factor)))


def _exact_ends(s: FloatArray, sigma: FloatArray) -> FloatArray:
    """``s`` (n, 2) clipped to [0, 1] and exactly (0, 0) and (1, 1) at the curve's ends (no rounding residue)."""
    s = np.clip(s, 0.0, 1.0)
    s[sigma <= 0.0] = 0.0
    s[sigma >= 1.0] = 1.0
    return s


@dataclass(frozen=True)
class Pchip:
    """Monotone piecewise-cubic Hermite interpolation (Fritsch and Carlson), with two derivatives.

    The slopes at the knots are the weighted harmonic means of the
    neighbouring secants (zero where they change sign), and the end slopes
    the three-point estimate kept within the secant's sign and three times
    its size: the interpolant is C1 and never overshoots monotone data.

    Parameters
    ----------
    x : ndarray, shape (m,)
        Strictly increasing knots, m >= 2.
    y : ndarray, shape (m,)
        Values at the knots.
    """

    x: FloatArray
    y: FloatArray
    slopes: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        h, secant = np.diff(self.x), np.diff(self.y) / np.diff(self.x)
        slopes = np.zeros(len(self.x))
        if len(h) == 1:
            slopes[:] = secant[0]
        else:
            w1, w2 = 2.0 * h[1:] + h[:-1], h[1:] + 2.0 * h[:-1]
            same = secant[:-1] * secant[1:] > 0.0
            with np.errstate(divide="ignore", invalid="ignore"):
                mean = (w1 + w2) / (w1 / secant[:-1] + w2 / secant[1:])
            slopes[1:-1] = np.where(same, mean, 0.0)
            slopes[0] = _end_slope(h[0], h[1], secant[0], secant[1])
            slopes[-1] = _end_slope(h[-1], h[-2], secant[-1], secant[-2])
        object.__setattr__(self, "slopes", slopes)

    def __call__(self, at: FloatArray, order: int = 0) -> FloatArray:
        """The interpolant (``order`` 0) or its first or second derivative at ``at`` (clipped to the knots)."""
        at = np.clip(np.asarray(at, dtype=float), self.x[0], self.x[-1])
        k = np.clip(np.searchsorted(self.x, at, side="right") - 1, 0, len(self.x) - 2)
        h = self.x[k + 1] - self.x[k]
        t = (at - self.x[k]) / h
        y0, y1, d0, d1 = self.y[k], self.y[k + 1], self.slopes[k] * h, self.slopes[k + 1] * h
        if order == 0:
            return (
                (2 * t**3 - 3 * t**2 + 1) * y0
                + (t**3 - 2 * t**2 + t) * d0
                + (-2 * t**3 + 3 * t**2) * y1
                + (t**3 - t**2) * d1
            )
        if order == 1:
            return ((6 * t**2 - 6 * t) * (y0 - y1) + (3 * t**2 - 4 * t + 1) * d0 + (3 * t**2 - 2 * t) * d1) / h
        return ((12 * t - 6) * (y0 - y1) + (6 * t - 4) * d0 + (6 * t - 2) * d1) / h**2


def _end_slope(h0: float, h1: float, secant0: float, secant1: float) -> float:
    """The one-sided three-point slope at an end, kept monotone."""
    slope = ((2.0 * h0 + h1) * secant0 - h0 * secant1) / (h0 + h1)
    if np.sign(slope) != np.sign(secant0):
        return 0.0
    if np.sign(secant0) != np.sign(secant1) and abs(slope) > 3.0 * abs(secant0):
        return 3.0 * secant0
    return float(slope)


@dataclass(frozen=True)
class MonotoneCurve:
    """A monotone coordination curve through chart points, C1 (:class:`Pchip` in chord length).

    Parameters
    ----------
    points : ndarray, shape (m, 2)
        ``(s1, s2)`` from (0, 0) to (1, 1), non-decreasing in both.
    """

    points: FloatArray
    sigma: FloatArray = field(init=False, repr=False)
    _splines: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        pts = np.maximum.accumulate(np.clip(np.asarray(self.points, dtype=float), 0.0, 1.0), axis=0)
        pts[0], pts[-1] = 0.0, 1.0
        chord = np.hypot(*np.diff(pts, axis=0).T)
        keep = np.concatenate([[True], chord > 1e-9])
        pts = pts[keep]
        sigma = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        sigma /= sigma[-1]
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "sigma", sigma)
        object.__setattr__(self, "_splines", tuple(Pchip(sigma, pts[:, i]) for i in range(2)))

    def evaluate(self, sigma: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s(sigma)``, ``ds/dsigma`` and ``d2s/dsigma2``, each shape (n, 2)."""
        sigma = np.clip(np.atleast_1d(np.asarray(sigma, dtype=float)), 0.0, 1.0)
        values = [np.stack([spline(sigma, nu) for spline in self._splines], axis=1) for nu in range(3)]
        return _exact_ends(values[0], sigma), values[1], values[2]

    def crossings(self, arm: int, levels: FloatArray) -> FloatArray:
        """``sigma`` where ``s_arm`` first reaches each level in ``levels`` (inside (0, 1)), sorted."""
        sigma = np.linspace(0.0, 1.0, 4001)
        s = self.evaluate(sigma)[0][:, arm]
        spline, found = self._splines[arm], []
        for level in levels:
            k = int(np.searchsorted(s, level, side="left"))
            if 0 < k < len(sigma):
                lo, hi = sigma[k - 1], sigma[k]
                for _ in range(50):
                    # Inside (0, 1) evaluate's s is the spline's value clipped to [0, 1]; an array of one, as
                    # there, since numpy's scalar and array arithmetic may round differently.
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if min(max(float(spline(np.array([mid]))[0]), 0.0), 1.0) < level else (lo, mid)
                found.append(0.5 * (lo + hi))
        return np.unique(np.asarray(found, dtype=float))


@dataclass(frozen=True)
class QuadraticCurve:
    """A monotone coordination curve, quadratic in ``sigma`` between knots (C1).

    The form the NLP's solution takes, and the exact form of any schedule
    written against its own normalized time: between knots ``ds/dsigma`` is
    linear, so ``s`` is quadratic and ``d2s/dsigma2`` constant.

    Parameters
    ----------
    sigma : ndarray, shape (K + 1,)
        Knots from 0 to 1, increasing.
    points : ndarray, shape (K + 1, 2)
        ``s`` at the knots.
    slopes : ndarray, shape (K + 1, 2)
        ``ds/dsigma`` at the knots, >= 0.
    """

    sigma: FloatArray
    points: FloatArray
    slopes: FloatArray

    def evaluate(self, sigma: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s(sigma)``, ``ds/dsigma`` and ``d2s/dsigma2``, each shape (n, 2)."""
        sigma = np.clip(np.atleast_1d(np.asarray(sigma, dtype=float)), 0.0, 1.0)
        k = np.clip(np.searchsorted(self.sigma, sigma, side="right") - 1, 0, len(self.sigma) - 2)
        h = np.diff(self.sigma)[k][:, None]
        tau = (sigma - self.sigma[k])[:, None]
        curvature = (self.slopes[k + 1] - self.slopes[k]) / h
        s = self.points[k] + self.slopes[k] * tau + 0.5 * curvature * tau**2
        return _exact_ends(s, sigma), self.slopes[k] + curvature * tau, curvature

    def crossings(self, arm: int, levels: FloatArray) -> FloatArray:
        """``sigma`` where ``s_arm`` first reaches each level inside (0, 1), sorted."""
        found = []
        s, ds = self.points[:, arm], self.slopes[:, arm]
        for level in levels:
            k = int(np.searchsorted(s, level, side="left")) - 1
            if not 0 <= k < len(s) - 1:
                continue
            if s[k + 1] == level:
                # Reached exactly at a knot (an arm pinned at its corner): no root-finding error there.
                found.append(self.sigma[k + 1])
                continue
            h = self.sigma[k + 1] - self.sigma[k]
            a, b, c = 0.5 * (ds[k + 1] - ds[k]) / h, ds[k], s[k] - level
            roots = np.roots([a, b, c]) if abs(a) > 1e-14 else np.array([-c / b]) if b > 0 else np.array([0.0])
            tau = min((r.real for r in roots if abs(r.imag) < 1e-12 and -1e-12 <= r.real <= h + 1e-12), default=h)
            found.append(self.sigma[k] + float(np.clip(tau, 0.0, h)))
        return np.unique(np.asarray(found, dtype=float))


def settled(curve: QuadraticCurve, tolerance: float = SETTLE_TOLERANCE) -> QuadraticCurve:
    """The curve with each arm setting off and arriving outright instead of creeping.

    An optimizer gains nothing by finishing the last ``tolerance`` of the path
    of an arm that is not on the critical path, so its curves often creep
    there for a large part of the motion (a thousandth of the arm's speed,
    with accelerations that chatter around zero). From the last knot short of
    ``tolerance`` the arm's slope ``ds/dsigma`` now falls linearly to 0 over
    the span that covers exactly the rest of its path, and it rests at its
    goal from there; the start is the same, mirrored. Between knots the
    curve stays quadratic and consistent. The schedule it gives is verified
    like any other.
    """
    points, slopes = curve.points.copy(), curve.slopes.copy()
    h = np.diff(curve.sigma)
    for arm in range(2):
        _settle_end(points[:, arm], slopes[:, arm], h, tolerance)
        mirrored_points, mirrored_slopes = 1.0 - points[::-1, arm], slopes[::-1, arm].copy()
        before = mirrored_points.copy()
        _settle_end(mirrored_points, mirrored_slopes, h[::-1].copy(), tolerance)
        # Only the settled knots are written back: 1 - (1 - s) is not always s, and a corner's knot must
        # keep its exact level to be recognised as a rest.
        changed = (mirrored_points != before)[::-1]
        points[changed, arm] = 1.0 - mirrored_points[::-1][changed]
        slopes[:, arm] = mirrored_slopes[::-1]
    return QuadraticCurve(curve.sigma, points, slopes)


def _settle_end(s: FloatArray, d: FloatArray, h: FloatArray, tolerance: float) -> None:
    """In place: from the last knot ``tolerance`` short of 1, slow linearly to rest exactly at 1 and stay."""
    short = np.flatnonzero(1.0 - s >= tolerance)
    if not short.size or d[short[-1]] <= 0.0:
        return
    k = int(short[-1])
    reach = np.cumsum(h[k:])
    # A slope falling linearly from d_k to 0 over 2 (1 - s_k) / d_k covers the rest of the path.
    m = int(np.searchsorted(reach, 2.0 * (1.0 - s[k]) / d[k])) + 1
    if k + m >= len(s) - 1:
        return
    x = np.concatenate([[0.0], reach[:m]]) / reach[m - 1]
    # The knots fall on the span only roughly: a bump x (1 - x) that keeps d_k and the final 0 makes the
    # trapezoids cover the rest exactly; the slopes (1 - x) (d_k + c x) stay >= 0 while c >= -d_k.
    fall, bump = d[k] * (1.0 - x), x * (1.0 - x)
    area = [float(np.sum(h[k : k + m] * (p[:-1] + p[1:]) / 2.0)) for p in (fall, bump)]
    c = (1.0 - s[k] - area[0]) / area[1]
    if c < -d[k]:
        return
    profile = fall + c * bump
    d[k : k + m + 1] = profile
    d[k + m + 1 :] = 0.0
    s[k + 1 : k + m + 1] = s[k] + np.cumsum(h[k : k + m] * (profile[:-1] + profile[1:]) / 2.0)
    s[k + m :] = 1.0


@dataclass(frozen=True)
class CurveMotion:
    """Both arms along one monotone curve, timed by one law ``sigma(t)``.

    Parameters
    ----------
    curve : MonotoneCurve
    law : TimeLaw
        ``sigma(t)`` from 0 to 1, at rest at both ends.
    """

    curve: MonotoneCurve | QuadraticCurve
    law: TimeLaw

    @property
    def duration(self) -> float:
        """Time until both arms rest at ``s = 1``, s."""
        return self.law.end

    def progress(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s``, ``ds/dt``, ``d2s/dt2`` at ``times`` (shape (n,)), each shape (n, 2)."""
        sigma, rate, accel = self.law.evaluate(times)
        s, ds, dds = self.curve.evaluate(sigma)
        return s, ds * rate[:, None], dds * rate[:, None] ** 2 + ds * accel[:, None]

    def knot_times(self) -> FloatArray:
        """Times where the motion's pieces join, s: the law's knots and where it passes the curve's."""
        return np.concatenate([self.law.t, np.interp(self.curve.sigma, self.law.x, self.law.t)])

    def scaled(self, factor: float) -> CurveMotion:
        """Slowed uniformly by ``factor`` about t = 0."""
        return CurveMotion(self.curve, self.law.scaled(factor))


@dataclass(frozen=True)
class ClockedMotion:
    """A coordination re-timed arm by arm: arm ``i`` is where ``base`` has it at plan time ``theta_i(t)``.

    Over step ``k`` (``k step <= t < (k + 1) step``) each clock's rate
    changes linearly, from ``rate[k]`` to ``rate[k + 1]``, so ``theta`` is
    quadratic there and starts the step at ``theta[k]`` (a clock may jump
    ahead at a step's start only while its arm rests, which leaves ``s``
    continuous, and a clock held at ``theta[k + 1]`` within the step stays
    there, its arm at rest). Then ``ds/dt = c v(theta)`` and
    ``d2s/dt2 = c^2 a(theta) + v(theta) dc/dt`` with ``v``, ``a`` the plan's.

    Parameters
    ----------
    base : Motion
    step : float
        s.
    theta, rate : ndarray, shape (m, 2)
        Each arm's clock, s, and its rate, at the step starts.
    duration : float
        Time until both arms rest at ``s = 1``, s; from then on both are at ``base``'s end.
    """

    base: Motion
    step: float
    theta: FloatArray
    rate: FloatArray
    duration: float

    def progress(self, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s``, ``ds/dt``, ``d2s/dt2`` at ``times`` (shape (n,)), each shape (n, 2)."""
        times = np.asarray(times, dtype=float)
        k = np.clip(np.floor(times / self.step).astype(int), 0, len(self.theta) - 1)
        after = np.minimum(k + 1, len(self.theta) - 1)
        into = (times - k * self.step)[:, None]
        change = (self.rate[after] - self.rate[k]) / self.step
        rate = self.rate[k] + change * into
        theta = self.theta[k] + self.rate[k] * into + 0.5 * change * into**2
        # A clock held at a wait point inside a planned rest (the replay's clamp) stops there: its arm is
        # at rest, whatever its rate.
        held = (self.theta[after] < self.theta[k] + 0.5 * (self.rate[k] + self.rate[after]) * self.step - 1e-12) & (
            theta >= self.theta[after]
        )
        theta = np.where(held, self.theta[after], theta)
        rate, change = np.where(held, 0.0, rate), np.where(held, 0.0, change)
        theta = np.clip(theta, 0.0, self.base.duration)
        # From its duration on both arms are at the plan's end, at rest (the last step may stop short of it
        # by rounding, or by the 1e-9 of s within which a replay counts an arm arrived).
        theta[times >= self.duration] = self.base.duration
        parts = [self.base.progress(theta[:, i]) for i in range(2)]
        s, sd, sdd = (np.column_stack([parts[0][j][:, 0], parts[1][j][:, 1]]) for j in range(3))
        return s, sd * rate, sdd * rate**2 + sd * change

    def knot_times(self) -> FloatArray:
        """Times where the motion's pieces join, s: the clock steps, and where each clock reaches a knot of ``base``.

        The latter are read between the steps' clock values (to within
        ``dc/dt step^2 / 8`` of plan time).
        """
        steps = np.arange(len(self.theta)) * self.step
        base = self.base.knot_times()
        reached = [np.interp(base, self.theta[:, i], steps) for i in range(2)]
        return np.concatenate([steps, *reached])

    def scaled(self, factor: float) -> ClockedMotion:
        """Slowed uniformly by ``factor`` about t = 0 (the clocks run ``factor`` times slower)."""
        return ClockedMotion(self.base, self.step * factor, self.theta, self.rate / factor, self.duration * factor)


#: Any coordination: its ``duration``, ``progress(times)`` and ``scaled(factor)`` are all the pipeline uses.
Motion = Union[IndependentMotion, CurveMotion, ClockedMotion, "RetimedMotion"]  # a forward reference: no `|`


def joint_limits(scenario: Scenario) -> tuple[FloatArray, FloatArray]:
    """Velocity and acceleration limits of the four joints (robot 1's two, then robot 2's), each shape (4,)."""
    return tuple(  # type: ignore[return-value]
        np.concatenate([np.asarray(getattr(arm, key), dtype=float) for arm in scenario.arms])
        for key in ("velocity_limit", "acceleration_limit")
    )


def combined_path(scenario: Scenario, curve: MonotoneCurve | QuadraticCurve):
    """The four-joint path ``sigma -> (q1(s1(sigma)), q2(s2(sigma)))`` with exact chain-rule derivatives."""
    robots = scenario.robots

    def evaluate(sigma: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        s, ds, dds = curve.evaluate(sigma)
        parts = [robot.evaluate(s[:, i]) for i, robot in enumerate(robots)]
        q = np.concatenate([p[0] for p in parts], axis=1)
        dq = np.concatenate([p[1] * ds[:, i : i + 1] for i, p in enumerate(parts)], axis=1)
        ddq = np.concatenate(
            [p[2] * ds[:, i : i + 1] ** 2 + p[1] * dds[:, i : i + 1] for i, p in enumerate(parts)], axis=1
        )
        return q, dq, ddq

    return evaluate


def time_curve(
    scenario: Scenario, curve: MonotoneCurve | QuadraticCurve, convergence: float = CURVE_CONVERGENCE
) -> CurveMotion:
    """TOPPRA along a coordination curve, resting wherever an arm passes a sharp corner while moving.

    An arm whose ``ds/dsigma`` vanishes where it reaches its corner is already
    at rest there, so the combined path has no kink and the other arm need not stop.
    ``convergence`` is :func:`~coordchart.schedule.reachability.time_optimal_law`'s.
    """
    stops = [0.0, 1.0]
    joints = [NO_JOINTS]
    for i, robot in enumerate(scenario.robots):
        crossing = curve.crossings(i, np.asarray(robot.corners))
        if crossing.size:
            moving = curve.evaluate(crossing)[1][:, i] > CORNER_SLOPE
            stops.extend(crossing[moving])
            joints.append(crossing[~moving])
        joints.append(curve.crossings(i, robot.path.joints))
    limits = joint_limits(scenario)
    law = rest_to_rest_law(
        combined_path(scenario, curve),
        np.unique(stops),
        limits[0],
        limits[1],
        np.unique(np.concatenate(joints)),
        convergence=convergence,
        knots=curve.sigma[1:-1],
    )
    return CurveMotion(curve, law)


def arm_law(
    scenario: Scenario, arm: int, interval: tuple[float, float] = (0.0, 1.0), convergence: float = CONVERGENCE
) -> TimeLaw:
    """Arm ``arm``'s own time-optimal rest-to-rest law over ``interval`` of s, resting at its sharp corners."""
    robot = scenario.robots[arm]
    return rest_to_rest_law(
        robot.evaluate,
        _stops(robot, interval),
        robot.arm.velocity_limit,
        robot.arm.acceleration_limit,
        robot.path.joints,
        convergence=convergence,
    )


def arm_bound(scenario: Scenario, arm: int, guide: TimeLaw | None = None) -> TimeBound:
    """Provable lower bounds on arm ``arm``'s times (:func:`~coordchart.schedule.reachability.law_bound`).

    ``guide``, the arm's own law (:func:`arm_law`), places grid points where it is slow; the
    bound holds whatever it is.
    """
    robot = scenario.robots[arm]
    return rest_to_rest_bound(
        robot.evaluate,
        _stops(robot, (0.0, 1.0)),
        robot.arm.velocity_limit,
        robot.arm.acceleration_limit,
        robot.path.joints,
        guide,
    )


def _stops(robot, interval: tuple[float, float]) -> FloatArray:
    """The interval's ends and the sharp corners inside it."""
    lo, hi = interval
    return np.array([lo, *(c for c in robot.corners if lo < c < hi), hi])


@dataclass(frozen=True)
class Trajectory:
    """Joint trajectories of both arms sampled uniformly in time.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Times, s, step ``dt`` from 0; ``t[-1]`` is the duration.
    s : ndarray, shape (n, 2)
        Normalized travelled distance of each arm.
    q, qd, qdd : ndarray, shape (n, 4)
        ``(robot1_q1, robot1_q2, robot2_q1, robot2_q2)`` in rad, rad/s, rad/s^2.
    """

    t: FloatArray
    s: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray

    @property
    def duration(self) -> float:
        """Last sample time, s."""
        return float(self.t[-1])

    @property
    def dt(self) -> float:
        """Sample step, s."""
        return float(self.t[1] - self.t[0])


def joint_motion(
    scenario: Scenario, s: FloatArray, sd: FloatArray, sdd: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Joint positions, velocities and accelerations of both arms from their path progress.

    Parameters
    ----------
    s, sd, sdd : ndarray, shape (n, 2)
        ``s``, ``ds/dt`` and ``d2s/dt2`` of each arm.

    Returns
    -------
    q, qd, qdd : ndarray, shape (n, 4)
        rad, rad/s, rad/s^2 (chain rule through the exact joint paths).
    """
    q, qd, qdd = [], [], []
    for i, robot in enumerate(scenario.robots):
        qi, dqi, ddqi = robot.evaluate(s[:, i])
        q.append(qi)
        qd.append(dqi * sd[:, i : i + 1])
        qdd.append(ddqi * sd[:, i : i + 1] ** 2 + dqi * sdd[:, i : i + 1])
    return np.hstack(q), np.hstack(qd), np.hstack(qdd)


def sample(scenario: Scenario, motion: Motion, dt: float) -> tuple[Trajectory, Motion]:
    """Sample a coordination every ``dt`` seconds, ending exactly at its duration.

    The motion is first slowed by the least factor >= 1 that makes its
    duration a whole number of steps (so it lasts at most one step longer),
    the last row falls on the grid, and the limits hold all the more.

    Returns
    -------
    Trajectory, Motion
        The samples and the (slightly slowed) motion they were taken from.
    """
    steps = max(int(np.ceil(motion.duration / dt - 1e-9)), 1)
    motion = motion.scaled(steps * dt / motion.duration)
    t: FloatArray = np.arange(steps + 1, dtype=float) * dt
    t[-1] = motion.duration  # equal up to rounding; exact so the arms are exactly at rest in the last row
    s, sd, sdd = motion.progress(t)
    s[0], s[-1] = 0.0, 1.0
    return Trajectory(t, s, *joint_motion(scenario, s, sd, sdd)), motion
