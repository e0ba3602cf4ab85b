"""Feasible time-optimal laws: TOPP-RA's inner discretization, checked between its grid points.

The acceleration limit holds at both ends of every segment with the segment's
``u_k`` (TOPPRA's interpolation scheme) and the velocity limit at every grid
point. Between grid points the law is then checked densely, and wherever it
exceeds a limit the limit is tightened at that segment alone and the law
solved again (:func:`feasible_law`); the grid is refined until the duration
converges (:func:`time_optimal_law`), and :func:`rest_to_rest_law` joins the
pieces between the rests at sharp corners.
"""

from __future__ import annotations

import functools
import itertools

import numpy as np

from ...chart.types import ArrayLike, FloatArray
from ...errors import PlanningError
from ..model.timelaw import TimeLaw
from .passes import (
    CHECK_SHARE,
    CONVERGENCE,
    CORRECTION_ROUNDS,
    END_GRADING,
    INITIAL_DENSITY,
    JOINT_GAP,
    JOINT_REFINEMENT,
    JOINT_WINDOW,
    LEVEL_POINTS,
    LIMIT_TARGET,
    MAX_DENSITY,
    MIN_SEGMENTS,
    NO_JOINTS,
    PathFunction,
    _checked_samples,
    _excess,
    _grid_velocity_cap,
    _inner_rows,
    _Level,
    _maximal_profile,
    _segment_samples,
    _stage_profile,
    _StageRows,
)


def feasible_law(
    grid: FloatArray,
    dq: FloatArray,
    ddq: FloatArray,
    velocity_limit: ArrayLike,
    acceleration_limit: ArrayLike,
    guess: tuple[FloatArray, FloatArray] | None = None,
    level: _Level | None = None,
) -> FloatArray:
    """The feasible rows' maximal law on ``grid``, tightened locally until it holds at every sample.

    Parameters
    ----------
    grid : ndarray, shape (N + 1,)
    dq, ddq : ndarray, shape (N, P, dof)
        From :func:`_segment_samples`.
    velocity_limit, acceleration_limit : ndarray, shape (dof,)
    guess : (ndarray, ndarray), optional
        As for :func:`_maximal_profile`.
    level : _Level, optional
        The profile of a grid level on the same grid (its samples every other one of ``dq``), from
        which the first round's is solved (:meth:`_Level.first_round`).

    Returns
    -------
    ndarray, shape (N + 1,)
        ``x = (ds/dt)^2`` at the grid points; 0 at both ends.

    Raises
    ------
    PlanningError
        If the local tightening does not settle.
    """
    vlim, alim = np.asarray(velocity_limit, dtype=float), np.asarray(acceleration_limit, dtype=float)
    shrink = np.full(len(grid) - 1, LIMIT_TARGET)
    for round_ in range(CORRECTION_ROUNDS):
        if round_ == 0 and level is not None:
            x, controllable = level.first_round(_grid_velocity_cap(dq, vlim, shrink))
        else:
            x, controllable = _maximal_profile(_inner_rows(grid, dq, ddq, vlim, alim, shrink), guess)
        guess = controllable, x
        ratio = np.maximum(*_excess(grid, x, dq, ddq, vlim, alim))
        over = ratio > CHECK_SHARE
        if not over.any():
            return x
        # Tighten only the segments that broke a limit, by twice the share they broke it by.
        shrink[over] *= (LIMIT_TARGET / ratio[over]) ** 2
    raise PlanningError(f"the time law on [{grid[0]:.4g}, {grid[-1]:.4g}] did not settle within its limits")


def piece_grid(
    a: float, b: float, segments: int, joints: FloatArray = NO_JOINTS, knots: FloatArray = NO_JOINTS
) -> FloatArray:
    """Grid of ``segments`` on ``[a, b]``, finer towards both ends and around every path joint.

    Both ends of a piece are rest points, where the time a law spends is
    most sensitive to the grid, so the spacing there is :data:`END_GRADING`
    of the mean. Curvature, hence ``d2q/ds2``, may jump where two path pieces
    meet: within :data:`JOINT_WINDOW` of a joint the grid is
    :data:`JOINT_REFINEMENT` times finer, and the joint itself is a grid
    point, where the law's path acceleration may switch (the segments on
    either side see their own side of the jump: :func:`_segment_samples`).
    ``knots`` (a coordination curve's, where its own second derivative jumps
    mildly) get the grid point only.
    """
    uniform = np.linspace(0.0, 1.0, segments + 1)
    grid = a + (b - a) * (uniform - (1.0 - END_GRADING) * np.sin(2.0 * np.pi * uniform) / (2.0 * np.pi))
    grid[[0, -1]] = a, b
    joints, knots = (points[(points > a + 2 * JOINT_GAP) & (points < b - 2 * JOINT_GAP)] for points in (joints, knots))
    # A knot next to a joint would thin the joint away (the later of two close points goes).
    knots = knots[_distance_to(knots, joints) > JOINT_GAP]
    # Regular points next to a joint give way to it, so that thinning keeps the joint itself.
    regular = np.concatenate([grid, _joint_windows(a, b, segments, joints)])
    regular = regular[(_distance_to(regular, joints) > JOINT_GAP) | (regular == a) | (regular == b)]
    return _thinned(np.unique(np.concatenate([regular, joints, knots])), 0.5 * JOINT_GAP)


def _joint_windows(a: float, b: float, segments: int, joints: FloatArray) -> FloatArray:
    """The finer lattice points of ``[a, b]`` within :data:`JOINT_WINDOW` of a joint.

    One lattice serves all windows, so overlapping windows (a path of many
    short pieces) share their points: the grid grows with the length they
    cover, not with the number of joints.
    """
    if not joints.size:
        return NO_JOINTS
    lattice = np.linspace(a, b, segments * JOINT_REFINEMENT + 1)
    return lattice[_distance_to(lattice, joints) < JOINT_WINDOW]


def _distance_to(points: FloatArray, joints: FloatArray) -> FloatArray:
    """Distance from each of ``points`` to the nearest of ``joints`` (inf if there are none), shape of ``points``.

    By bisection in the sorted joints, so thousands of points and joints cost no more than sorting them.
    """
    if not joints.size:
        return np.full(points.shape, np.inf)
    joints = np.sort(joints)
    index = np.searchsorted(joints, points)
    before, after = joints[np.maximum(index - 1, 0)], joints[np.minimum(index, len(joints) - 1)]
    return np.minimum(np.abs(points - before), np.abs(points - after))


def _thinned(points: FloatArray, gap: float) -> FloatArray:
    """Sorted points without any closer than ``gap`` to the one before; both ends kept.

    Joints closer than the gap would give stages of almost no length.
    """
    keep = np.concatenate([[True], np.diff(points) >= gap])
    keep[-1] = True
    kept = points[keep]
    if len(kept) > 2 and kept[-1] - kept[-2] < gap:
        kept = np.delete(kept, -2)
    return kept


def _duration(grid: FloatArray, x: FloatArray) -> float:
    """Time of the piecewise-constant-``u`` law through ``(grid, x)``, s."""
    rate = np.sqrt(x)
    return float(np.sum(2.0 * np.diff(grid) / (rate[:-1] + rate[1:])))


def time_optimal_law(
    evaluate: PathFunction,
    interval: tuple[float, float],
    velocity_limit: ArrayLike,
    acceleration_limit: ArrayLike,
    joints: FloatArray = NO_JOINTS,
    convergence: float = CONVERGENCE,
    knots: FloatArray = NO_JOINTS,
) -> TimeLaw:
    """Time-optimal rest-to-rest law of a path parameter, every limit held everywhere on the path.

    The grid is doubled from :data:`INITIAL_DENSITY` until the duration moves
    by less than ``convergence`` (the discretization error is first order,
    so the last level is within about that share of the continuous optimum).

    Parameters
    ----------
    evaluate : callable
        ``x (m,) -> (q, dq/dx, d2q/dx2)``, each shape (m, dof), rad.
    interval : (float, float)
        Path parameter range ``[a, b]``.
    velocity_limit, acceleration_limit : ndarray, shape (dof,)
        rad/s and rad/s^2, used in full.
    joints : ndarray
        Path parameter values where ``d2q/dx2`` may jump (the grid is refined around them).
    knots : ndarray
        Where it may jump mildly (a coordination curve's knots: only bracketed).
    convergence : float
        Relative change of the duration between two levels that ends the refinement.

    Returns
    -------
    TimeLaw

    Raises
    ------
    PlanningError
        If no feasible parametrization exists.
    """
    a, b = interval
    segments = max(int(INITIAL_DENSITY * (b - a)), MIN_SEGMENTS)
    vlim, alim = np.asarray(velocity_limit, dtype=float), np.asarray(acceleration_limit, dtype=float)
    previous, coarse = np.inf, None
    while True:
        grid = piece_grid(a, b, segments, joints, knots)
        dq, ddq = _segment_samples(evaluate, grid, LEVEL_POINTS, np.concatenate([joints, knots]))
        guess = None if coarse is None else tuple(np.interp(grid, coarse[0], values) for values in coarse[1:])
        # The levels compare the rows' own laws; only the last is checked and tightened between samples
        # (that moves its duration by far less than the convergence share).
        stage = _StageRows.of(_inner_rows(grid, dq, ddq, vlim, alim))
        x, controllable = _stage_profile(stage, guess)
        duration = _duration(grid, x)
        if abs(previous - duration) <= convergence * duration or segments >= MAX_DENSITY * max(b - a, 1.0):
            level = _Level(stage, x, controllable)
            law = feasible_law(grid, *_checked_samples(evaluate, grid, dq, ddq), vlim, alim, level=level)
            return TimeLaw.from_grid(grid, np.sqrt(law))
        previous, segments, coarse = duration, 2 * segments, (grid, controllable, x)


def rest_to_rest_law(
    evaluate: PathFunction,
    stops: FloatArray,
    velocity_limit: ArrayLike,
    acceleration_limit: ArrayLike,
    joints: FloatArray = NO_JOINTS,
    convergence: float = CONVERGENCE,
    knots: FloatArray = NO_JOINTS,
) -> TimeLaw:
    """Time-optimal law over ``[stops[0], stops[-1]]`` resting at every inner stop.

    Sharp corners and waiting points are stops: the joint path's first
    derivative may jump there, which only a motion at rest can follow.
    ``joints`` are parameter values where the second derivative may jump.
    ``convergence`` and ``knots`` are :func:`time_optimal_law`'s, per piece.
    """
    return _over_pieces(
        stops,
        lambda piece: time_optimal_law(
            evaluate, piece, velocity_limit, acceleration_limit, joints, convergence=convergence, knots=knots
        ),
    )


def _over_pieces(stops: FloatArray, solve_piece):
    """``solve_piece((lo, hi))`` for every stretch between consecutive stops, joined end to end with ``then``."""
    parts = [solve_piece((float(lo), float(hi))) for lo, hi in itertools.pairwise(stops) if hi > lo]
    return functools.reduce(lambda joined, part: joined.then(part), parts)
