"""Monotone coordination curves through the chart: ``sigma -> (s1(sigma), s2(sigma))``.

- :class:`MonotoneCurve`: a shape-preserving cubic through chart points (the searched routes);
- :class:`QuadraticCurve`: ``C1`` piecewise-quadratic (the NLPs' curves), with :func:`settled`
  making an arm set off or arrive outright rather than creep.

Both are non-decreasing in each arm, start at (0, 0) and end at (1, 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...chart.types import FloatArray

#: Progress (units of s) within which an arm of an optimized curve sets off or arrives outright instead of
#: creeping (:func:`settled`).
SETTLE_TOLERANCE = 5e-3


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
        levels = np.asarray(levels, dtype=float)
        k = np.searchsorted(s, levels, side="left")
        inside = (k > 0) & (k < len(sigma))
        levels, lo, hi = levels[inside], sigma[k[inside] - 1], sigma[k[inside]]
        spline = self._splines[arm]
        # All levels bisected at once; inside (0, 1) evaluate's s is the spline's value clipped to [0, 1].
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            below = np.clip(spline(mid), 0.0, 1.0) < levels
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        return np.unique(0.5 * (lo + hi))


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
        """``s(sigma)``, ``ds/dsigma`` and ``d2s/dsigma2``, each shape (n, arms)."""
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
    for arm in range(points.shape[1]):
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
