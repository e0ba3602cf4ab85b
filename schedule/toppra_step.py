"""TOPPRA on exact joint paths: the time-optimal law of a path parameter.

toppra only sees a callable path; the exact joint path and its derivatives
come from :mod:`chart` (for one arm) or from the chain rule through a
coordination curve (for both arms), never from a spline through samples.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Callable

import numpy as np
import toppra
import toppra.algorithm as ta
import toppra.constraint as constraint
from numpy.typing import NDArray

from chart.errors import PlanningError
from schedule.timelaw import TimeLaw

FloatArray = NDArray[np.float64]
PathFunction = Callable[[FloatArray], tuple[FloatArray, FloatArray, FloatArray]]

#: TOPPRA enforces limits at grid points only; this share of each limit is used so that the motion
#: between grid points stays inside the true limit.
LIMIT_SHARE = 0.998
NO_JOINTS = np.empty(0)
#: Half-width of the grid-point pair placed around each path joint.
JOINT_GAP = 1e-7
#: Grid points per unit of path parameter.
GRID_DENSITY = 500

logging.getLogger("toppra").setLevel(logging.ERROR)


class _CallablePath(toppra.interpolator.AbstractGeometricPath):
    """Adapts ``evaluate(x) -> (q, dq, ddq)`` to toppra's path interface."""

    def __init__(self, evaluate: PathFunction, interval: tuple[float, float], dof: int) -> None:
        self._evaluate = evaluate
        self._interval = np.array(interval, dtype=float)
        self._dof = dof

    def __call__(self, path_positions, order: int = 0):
        scalar = np.isscalar(path_positions) or np.ndim(path_positions) == 0
        values = self._evaluate(np.atleast_1d(np.asarray(path_positions, dtype=float)))[order]
        return values[0] if scalar else values

    @property
    def dof(self) -> int:
        return self._dof

    @property
    def path_interval(self):
        return self._interval


def time_optimal_law(
    evaluate: PathFunction,
    interval: tuple[float, float],
    velocity_limit: FloatArray,
    acceleration_limit: FloatArray,
    grid: FloatArray | None = None,
    start_time: float = 0.0,
    limit_share: float = LIMIT_SHARE,
) -> TimeLaw:
    """Time-optimal rest-to-rest law of a path parameter under joint limits.

    Parameters
    ----------
    evaluate : callable
        ``x (m,) -> (q, dq/dx, d2q/dx2)``, each shape (m, dof), rad.
    interval : (float, float)
        Path parameter range ``[a, b]``.
    velocity_limit, acceleration_limit : ndarray, shape (dof,)
        rad/s and rad/s^2.
    grid : ndarray, optional
        TOPPRA grid points from ``a`` to ``b``; uniform at :data:`GRID_DENSITY` by default.
    start_time : float
        Time of the law's first knot, s.
    limit_share : float
        Share of each limit TOPPRA may use; 1 gives the true optimum (for bounds).

    Returns
    -------
    TimeLaw

    Raises
    ------
    PlanningError
        If TOPPRA finds no feasible parametrization.
    """
    a, b = interval
    if grid is None:
        grid = default_grid(a, b)
    vlim = limit_share * np.asarray(velocity_limit, dtype=float)
    alim = limit_share * np.asarray(acceleration_limit, dtype=float)
    path = _CallablePath(evaluate, (a, b), len(vlim))
    instance = ta.TOPPRA(
        [
            constraint.JointVelocityConstraint(np.stack([-vlim, vlim], axis=1)),
            constraint.JointAccelerationConstraint(
                np.stack([-alim, alim], axis=1), discretization_scheme=constraint.DiscretizationType.Interpolation
            ),
        ],
        path,
        gridpoints=grid,
        solver_wrapper="seidel",
    )
    instance.compute_parameterization(0.0, 0.0)
    data = instance.problem_data
    if data.return_code != ta.ParameterizationReturnCode.Ok or data.sd_vec is None:
        raise PlanningError(f"TOPPRA found no feasible time law on [{a:.4g}, {b:.4g}] ({data.return_code})")
    rate = np.asarray(data.sd_vec, dtype=float)
    rate[[0, -1]] = 0.0
    return TimeLaw.from_grid(grid, rate, start_time)


def default_grid(a: float, b: float, joints: FloatArray = NO_JOINTS) -> FloatArray:
    """Uniform TOPPRA grid on ``[a, b]`` with a close pair of points around each path joint.

    Curvature, hence ``d2q/ds2``, may jump where two path pieces meet; grid
    points just before and after let TOPPRA see both sides of the jump.
    """
    grid = np.linspace(a, b, max(int(GRID_DENSITY * (b - a)), 40) + 1)
    inner = joints[(joints > a + 2 * JOINT_GAP) & (joints < b - 2 * JOINT_GAP)]
    return _thinned(np.unique(np.concatenate([grid, inner - JOINT_GAP, inner + JOINT_GAP])), 0.5 * JOINT_GAP)


def _thinned(points: FloatArray, gap: float) -> FloatArray:
    """Sorted points without any closer than ``gap`` to the previous one; both ends kept.

    Joints closer than the gap would give TOPPRA stages of almost no length.
    """
    kept = [points[0]]
    for p in points[1:-1]:
        if p - kept[-1] >= gap:
            kept.append(p)
    if len(kept) > 1 and points[-1] - kept[-1] < gap:
        kept.pop()
    kept.append(points[-1])
    return np.asarray(kept)


def rest_to_rest_law(
    evaluate: PathFunction,
    stops: FloatArray,
    velocity_limit: FloatArray,
    acceleration_limit: FloatArray,
    joints: FloatArray = NO_JOINTS,
    limit_share: float = LIMIT_SHARE,
) -> TimeLaw:
    """Time-optimal law over ``[stops[0], stops[-1]]`` resting at every inner stop.

    Sharp corners and waiting points are stops: the joint path's first
    derivative may jump there, which only a motion at rest can follow.
    ``joints`` are parameter values where the second derivative may jump.
    """
    laws = [
        time_optimal_law(
            evaluate,
            (float(lo), float(hi)),
            velocity_limit,
            acceleration_limit,
            grid=default_grid(float(lo), float(hi), joints),
            limit_share=limit_share,
        )
        for lo, hi in itertools.pairwise(stops)
        if hi > lo
    ]
    law = laws[0]
    for nxt in laws[1:]:
        law = law.then(nxt)
    return law
