"""Provable lower bounds on a path's time laws: an outer relaxation every continuous law satisfies.

Averaging ``qdd_j = (q_j' x)'/2 + q_j'' x/2`` over a segment in ``s`` gives
``(q_j'(s_{k+1}) x_{k+1} - q_j'(s_k) x_k) / (2 Delta_k) + avg(q_j'' x)/2``
in ``[-A_j, A_j]``; the average differs from the trapezoid of its end
values by at most ``L Delta_k / 4``, ``L`` a bound on ``|(q_j'' x)'|`` over
the segment, and the relaxed rows allow exactly that much more. The
velocity limit holds pointwise, at the grid points too. The largest law of
the relaxation is therefore at least as fast as any feasible law, and its
segment times bound every arm's times from below (:class:`TimeBound`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...chart.types import ArrayLike, FloatArray
from ..model.timelaw import TimeLaw
from .laws import _over_pieces, piece_grid
from .passes import (
    MIN_SEGMENTS,
    NO_JOINTS,
    SAMPLING_SAFETY,
    PathFunction,
    _greatest,
    _least,
    _maximal_profile,
    _Rows,
    _segment_samples,
    _velocity_cap,
)

#: Grid segments per unit of path parameter of a lower bound.
BOUND_DENSITY = 2048
#: Rounds that tighten a lower bound's bounds on x over each segment.
BOUND_ROUNDS = 2
#: Points of a lower bound's grid at equal times of a feasible law of the same path.
GUIDE_POINTS = 16384


@dataclass(frozen=True)
class TimeBound:
    """Lower bounds on the times of every feasible rest-to-rest law of one path, at grid points.

    Parameters
    ----------
    grid : ndarray, shape (N + 1,)
        Path positions, increasing.
    elapsed : ndarray, shape (N + 1,)
        ``elapsed[k]``: a lower bound on the time any feasible law takes from
        the start to ``grid[k]``; ``elapsed[-1] - elapsed[k]`` one on the time
        from ``grid[k]`` to the end, s.
    """

    grid: FloatArray
    elapsed: FloatArray

    @property
    def duration(self) -> float:
        """A lower bound on the duration of every feasible law, s."""
        return float(self.elapsed[-1])

    def arrival(self, s: FloatArray) -> FloatArray:
        """Least time to reach each ``s`` (the grid point at or before it), s."""
        k = np.clip(np.searchsorted(self.grid, s, side="right") - 1, 0, len(self.grid) - 1)
        return self.elapsed[k]

    def remaining(self, s: FloatArray) -> FloatArray:
        """Least time from each ``s`` to the end (from the grid point at or after it), s."""
        k = np.clip(np.searchsorted(self.grid, s, side="left"), 0, len(self.grid) - 1)
        return self.elapsed[-1] - self.elapsed[k]

    def then(self, other: TimeBound) -> TimeBound:
        """This path followed by ``other`` (they meet at a rest point)."""
        return TimeBound(
            np.concatenate([self.grid, other.grid[1:]]),
            np.concatenate([self.elapsed, self.elapsed[-1] + other.elapsed[1:]]),
        )


def _outer_rows(
    grid: FloatArray, dq: FloatArray, ddq: FloatArray, vlim: FloatArray, alim: FloatArray, x_segment: FloatArray
) -> tuple[_Rows, tuple[FloatArray, FloatArray]]:
    """The relaxed rows every feasible law satisfies, given a bound on its ``x`` over each segment.

    Parameters
    ----------
    dq, ddq : ndarray, shape (N, P, dof)
        From :func:`_segment_samples`.
    x_segment : ndarray, shape (N,)
        Upper bound of ``x`` anywhere on each segment.

    Returns
    -------
    rows : _Rows
    rates : (ndarray, ndarray), each shape (N,)
        Upper bounds of ``u`` and of ``-u`` anywhere on each segment (:func:`_rate_bounds`).
    """
    rising, falling = _rate_bounds(dq, ddq, alim, x_segment)
    delta = np.diff(grid)
    spacing = (delta / (dq.shape[1] - 1))[:, None, None]
    # The average of q_j'' x over a segment is within L delta / 4 of its trapezoid, where
    # L >= |(q_j'' x)'| = |q_j''' x + 2 q_j'' u|; q''' comes from differences of the dense samples.
    third = _greatest(np.abs(np.diff(ddq, axis=1)) / spacing, axis=1)
    steepest = np.maximum(rising, falling)[:, None]
    lipschitz = third * x_segment[:, None] + 2.0 * _greatest(np.abs(ddq), axis=1) * steepest
    slack = np.vstack([SAMPLING_SAFETY * lipschitz * delta[:, None] / 4.0, np.zeros((1, dq.shape[2]))])
    start_dq, start_ddq = np.vstack([dq[:, 0], dq[-1:, -1]]), np.vstack([ddq[:, 0], ddq[-1:, -1]])
    end_dq, end_ddq = np.vstack([dq[:, -1], dq[-1:, -1]]), np.vstack([ddq[:, -1], ddq[-1:, -1]])
    step = np.append(delta, 1.0)[:, None]
    a = end_dq + step * end_ddq / 2.0
    b = (end_dq - start_dq) / (2.0 * step) + (start_ddq + end_ddq) / 4.0
    upper = alim[None, :] + slack
    return _Rows(grid, a, b, -upper, upper, _velocity_cap(start_dq, vlim[None, :])), (rising, falling)


def _rate_bounds(
    dq: FloatArray, ddq: FloatArray, alim: FloatArray, x_segment: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Bounds of ``u`` and ``-u`` anywhere on each segment, each shape (N,).

    Joint ``j``'s limit alone gives ``u <= (A_j + max(0, -sign(q_j') q_j'') x) / |q_j'|`` and
    ``-u <= (A_j + max(0, sign(q_j') q_j'') x) / |q_j'|`` for ``0 <= x <= x_segment``.
    """
    toward = np.sign(dq) * ddq
    x = x_segment[:, None, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        up = _least((alim + np.maximum(-toward, 0.0) * x) / np.abs(dq))
        down = _least((alim + np.maximum(toward, 0.0) * x) / np.abs(dq))
    return SAMPLING_SAFETY * _greatest(up), SAMPLING_SAFETY * _greatest(down)


def _segment_time_bounds(
    grid: FloatArray, x_hat: FloatArray, rates: tuple[FloatArray, FloatArray], x_segment: FloatArray
) -> FloatArray:
    """Least time on each segment of any ``x`` at most ``x_hat`` at its ends and ``x_segment`` on it.

    Such an ``x`` grows by at most ``2 U+`` and falls by at most ``2 U-`` per unit of ``s``, so it
    stays under the tent ``min(x_k + 2 U+ (s - s_k), x_{k+1} + 2 U- (s_{k+1} - s))``, over which
    ``int ds / sqrt(x)`` is exact.

    Returns
    -------
    ndarray, shape (N,)
        s.
    """
    rising, falling = rates
    delta = np.diff(grid)
    left, right = x_hat[:-1], x_hat[1:]
    peak = np.clip((right - left + 2.0 * falling * delta) / (2.0 * (rising + falling)), 0.0, delta)
    rise = 2.0 * peak / (np.sqrt(left + 2.0 * rising * peak) + np.sqrt(left))
    fall = 2.0 * (delta - peak) / (np.sqrt(right + 2.0 * falling * (delta - peak)) + np.sqrt(right))
    return np.maximum(rise + fall, delta / np.sqrt(x_segment))


def law_bound(
    evaluate: PathFunction,
    interval: tuple[float, float],
    velocity_limit: ArrayLike,
    acceleration_limit: ArrayLike,
    joints: FloatArray = NO_JOINTS,
    guide: TimeLaw | None = None,
) -> TimeBound:
    """Provable lower bounds on the time of every feasible rest-to-rest law over ``interval``.

    Argument: any feasible continuous law's ``x`` at the grid points
    satisfies the outer rows (module docstring), so it is at most their
    pointwise maximal solution ``x_hat``: the greedy forward pass is maximal
    because each row's cap on ``x_{k+1}`` grows with ``x_k`` (rows where it
    would not, a joint whose ``dq/ds`` nearly vanishes, are dropped, which
    only relaxes further). On a segment ``|u|`` is bounded through every
    joint's limit by the bound on ``x`` there, so ``x`` stays under a tent
    over its end values, which bounds the segment's time from below
    (:func:`_segment_time_bounds`). The bound on ``x`` over a segment starts
    as the velocity cap and is tightened to the tent's top in
    :data:`BOUND_ROUNDS` rounds, each of them valid on its own.

    The argument holds on any grid, so the grid is chosen where the
    relaxation loses most time: :data:`BOUND_DENSITY` segments per unit of
    path parameter and a point every :data:`GUIDE_POINTS`-th of the duration
    of ``guide``, a feasible law of the same path (its slow stretches and
    rest points get the most points).
    """
    a, b = interval
    vlim, alim = np.asarray(velocity_limit, dtype=float), np.asarray(acceleration_limit, dtype=float)
    grid = piece_grid(a, b, max(int(BOUND_DENSITY * (b - a)), MIN_SEGMENTS), joints, _guide_points(guide, a, b))
    dq, ddq = _segment_samples(evaluate, grid, jumps=joints)
    delta = np.diff(grid)
    caps = _velocity_cap(dq.reshape(-1, dq.shape[2]), vlim).reshape(len(delta), -1)
    x_segment = SAMPLING_SAFETY * _greatest(caps)
    # The guide's squared rate is near the relaxed profile: the passes then run vectorized.
    guess = None if guide is None else (np.interp(grid, guide.x, guide.v**2),) * 2
    for _ in range(BOUND_ROUNDS):
        rows, rates = _outer_rows(grid, dq, ddq, vlim, alim, x_segment)
        x, controllable = _maximal_profile(_monotone_rows(rows), guess)
        guess = controllable, x
        # Round-off in the passes may leave x a hair low: lift it before it bounds anything.
        x_hat = x * (1.0 + 1e-8) + 1e-15
        x_segment = np.minimum(
            x_segment, np.minimum(x_hat[:-1] + 2.0 * rates[0] * delta, x_hat[1:] + 2.0 * rates[1] * delta)
        )
    times = _segment_time_bounds(grid, x_hat, rates, x_segment)
    return TimeBound(grid, np.concatenate([[0.0], np.cumsum(times)]))


def _guide_points(guide: TimeLaw | None, a: float, b: float) -> FloatArray:
    """Where ``guide`` is at every :data:`GUIDE_POINTS`-th of its duration, inside ``(a, b)``."""
    if guide is None:
        return NO_JOINTS
    points = np.interp(np.linspace(guide.start, guide.end, GUIDE_POINTS + 1), guide.t, guide.x)
    return points[(points > a) & (points < b)]


def _monotone_rows(rows: _Rows) -> _Rows:
    """The rows without those whose cap on ``x_{k+1}`` falls as ``x_k`` grows (``1 - 2 Delta b / a <= 0``)."""
    delta = np.append(np.diff(rows.grid), 0.0)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        keep = (rows.a != 0.0) & (1.0 - 2.0 * delta * rows.b / rows.a > 0.0)
    return _Rows(
        rows.grid, rows.a, rows.b, np.where(keep, rows.lower, -np.inf), np.where(keep, rows.upper, np.inf), rows.x_max
    )


def rest_to_rest_bound(
    evaluate: PathFunction,
    stops: FloatArray,
    velocity_limit: ArrayLike,
    acceleration_limit: ArrayLike,
    joints: FloatArray = NO_JOINTS,
    guide: TimeLaw | None = None,
) -> TimeBound:
    """:func:`law_bound` over ``[stops[0], stops[-1]]`` for laws that rest at every inner stop."""
    return _over_pieces(
        stops, lambda piece: law_bound(evaluate, piece, velocity_limit, acceleration_limit, joints, guide)
    )
