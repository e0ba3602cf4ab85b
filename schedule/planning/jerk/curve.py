"""A chart curve smooth enough to be followed with bounded jerk, and the motion along it.

The chosen schedule's chart curve is only C1 (its knots, the corners where
one arm starts while the other moves), and any motion that passes a jump of
curvature at speed jumps in acceleration. :class:`SmoothCurve` replaces it
by the uniform quintic B-spline whose coefficients are the schedule's own
``s_i(t)`` every ``W`` seconds (Schoenberg's variation-diminishing spline):
C4, monotone in both arms wherever the schedule is, exactly at rest at both
ends, and within about ``W^2 |s''| / 4`` of the schedule. Its parameter
``u`` is the schedule's own time shifted by ``2 W``, so ``u(t) = t`` is the
chosen law itself along the smoothed curve. :class:`HermiteLaw` integrates a
time law along it exactly; :class:`RetimedMotion` is the resulting motion.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

from ....chart.scenario import Scenario
from ....chart.types import FloatArray
from ...model.motion import Motion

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
#: The pieces' derivatives of order 0 to 3 (``[order][m]``, coefficients of ``t**p``), taken once.
PIECE_DERIVATIVES = tuple(
    tuple(np.polynomial.polynomial.polyder(piece, order) if order else piece for piece in PIECES) for order in range(4)
)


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
        return self._orders(u, 4)  # type: ignore[return-value]

    def positions(self, u: FloatArray) -> FloatArray:
        """``s`` at ``u`` (shape (n,)), shape (n, 2): :meth:`derivatives`' first, alone."""
        return self._orders(u, 1)[0]

    def _orders(self, u: FloatArray, orders: int) -> tuple[FloatArray, ...]:
        """``s`` and its derivatives in ``u`` up to order ``orders - 1`` at ``u`` (shape (n,)), each shape (n, 2)."""
        x = np.clip(np.asarray(u, dtype=float), 0.0, self.end) / self.width + DEGREE + 1
        first = np.clip(np.floor(x).astype(int), DEGREE + 1, len(self.coefficients) - 2)
        t = x - first
        # Offsets from the piece's first coefficient: exactly zero derivatives where all are equal (rests).
        base = self.coefficients[first - DEGREE]
        active = np.stack([self.coefficients[first - m] - base for m in range(DEGREE + 1)], axis=1)
        out = []
        for order in range(orders):
            basis = np.stack([np.polynomial.polynomial.polyval(t, c) for c in PIECE_DERIVATIVES[order]], axis=1)
            value = np.einsum("nm,nmi->ni", basis, active) / self.width**order
            out.append(np.clip(value + base, 0.0, 1.0) if order == 0 else value)
        out[0][np.asarray(u) >= self.end] = 1.0
        return tuple(out)

    def first_reach(self, arm: int, level: float) -> float:
        """Least ``u`` where ``s_arm`` reaches ``level`` (bisection on the monotone spline), s."""
        lo, hi = 0.0, self.end
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.positions(np.array([mid]))[0, arm] < level else (lo, mid)
        return hi


def combined_derivatives(
    scenario: Scenario, curve: SmoothCurve, u: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The four-joint path ``Q(u) = q(s(u))`` and its first three derivatives in ``u``, each shape (n, 4)."""
    s, s1, s2, s3 = curve.derivatives(u)
    parts = []
    for i, robot in enumerate(scenario.robots):
        q, dq, ddq, dddq = robot.evaluate_with_third(s[:, i])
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
#: The basis's derivatives of each order 0 to 3, as coefficient rows (each shape (6, 6)).
HERMITE_ORDERS = tuple(
    np.array([np.pad(np.polynomial.polynomial.polyder(row, order), (0, order)) if order else row for row in HERMITE])
    for order in range(4)
)
#: :data:`HERMITE_ORDERS` side by side, shape (6, 24): a step's data times it gives every order's coefficients.
_HERMITE_ALL_ORDERS = np.hstack(HERMITE_ORDERS)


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
        # Positions relative to the step's first: the derivatives then carry no cancellation of u itself, which
        # would grow as 1/h^3 in the jerk on short steps.
        rise = self.u[k + 1] - self.u[k]
        zero = np.zeros_like(rise)
        data = np.stack([zero, h * self.v[k], h**2 * self.a[k], rise, h * self.v[k + 1], h**2 * self.a[k + 1]], axis=1)
        powers = tau[:, None] ** np.arange(DEGREE + 1)
        # Every order's polynomial coefficients of each step in one matrix product, then their values at tau.
        coefficients = (data @ _HERMITE_ALL_ORDERS).reshape(len(times), 4, DEGREE + 1)
        values = np.einsum("nop,np->no", coefficients, powers)
        out = [values[:, order] / h**order for order in range(4)]
        out[0] = out[0] + self.u[k]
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
