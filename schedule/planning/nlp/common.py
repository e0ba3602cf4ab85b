"""What both NLPs share: the chart's signed distance as a CasADi function, exact joint-path tables, solver records.

The signed distance is negative inside chart obstacles, so a clearance row
has a gradient back out (plain clearance is flat zero inside and IPOPT
reports the problem infeasible).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from ....chart.coordination import CoordinationChart
from ....chart.types import FloatArray
from ...model.curves import QuadraticCurve

#: Grid of the joint-derivative interpolants in s.
DERIVATIVE_SAMPLES = 257
#: Chart columns at most in the signed-distance interpolant (every few columns of a finer chart).
SD_COLUMNS = 201
#: Rows of the signed-distance interpolant in s2.
SD_ROWS = 151


@dataclass(frozen=True)
class NlpSolution:
    """One NLP solve.

    Parameters
    ----------
    success : bool
        IPOPT reported a solved (or acceptable) problem.
    status : str
        IPOPT's return status.
    iterations : int
    seconds : float
        Wall time of the solve, s.
    duration : float
        The NLP's own duration, s (not exported).
    curve : QuadraticCurve or None
        The optimized coordination curve (also when IPOPT stopped early; ``None`` only if it diverged).
    """

    success: bool
    status: str
    iterations: int
    seconds: float
    duration: float
    curve: QuadraticCurve | None
    formulation: ClassVar[str] = "path-rate"


def _corner_decelerations(robot) -> list[tuple[float, float]]:
    """``(s_c, A)`` per sharp corner: the largest ``|d2s/dt2|`` the joint limits allow at rest there."""
    pairs = []
    limits = np.asarray(robot.arm.acceleration_limit)
    for corner in robot.corners:
        _, before, _ = robot.evaluate(np.array([corner - 1e-7]))
        _, after, _ = robot.evaluate(np.array([corner + 1e-7]))
        steepest = np.maximum(np.abs(before[0]), np.abs(after[0]))
        pairs.append((float(corner), float(np.min(limits / np.maximum(steepest, 1e-12)))))
    return pairs


def _derivatives(robot) -> ca.Function:
    """``s -> (dq/ds (2,), d2q/ds2 (2,))``, linear between exact samples.

    The samples bracket every path joint and corner, where ``d2q/ds2`` (or
    ``dq/ds``) jumps: a B-spline through such a jump rings and gives the NLP
    acceleration limits that are not there.
    """
    breaks = np.concatenate([robot.path.joints, robot.corners])
    grid = np.unique(np.concatenate([np.linspace(0.0, 1.0, DERIVATIVE_SAMPLES), breaks - 1e-6, breaks + 1e-6]))
    grid = grid[(grid >= 0.0) & (grid <= 1.0)]
    _, dq, ddq = robot.evaluate(grid)
    # One table of the four columns: one interval lookup per evaluation instead of four.
    table = ca.interpolant(f"{robot.arm.name}_dq_ddq", "linear", [grid], np.column_stack([dq, ddq]).ravel())
    s = ca.MX.sym("s", 1, 1)
    values = table(ca.fmin(ca.fmax(s, 0.0), 1.0))
    return ca.Function(f"{robot.arm.name}_derivatives", [s], [values[:2], values[2:]])


def chart_distance(chart: CoordinationChart) -> ca.Function:
    """``(s1, s2) -> signed chart distance``, arguments clamped to the chart (built once, shared by the NLPs)."""
    rows = np.linspace(0.0, 1.0, SD_ROWS)
    # The fit costs grow faster than the grid, so its size is fixed whatever the chart's resolution.
    s1, distance = chart.signed_distance(rows, column_step=max(1, (chart.columns - 1) // (SD_COLUMNS - 1)))
    point = ca.MX.sym("p", 2, 1)
    return ca.Function("sd", [point], [_cubic_interpolant(ca.fmin(ca.fmax(point, 0.0), 1.0), [s1, rows], distance)])


def _cubic_interpolant(point, grids: list[FloatArray], values: FloatArray):
    """The tensor-product cubic B-spline through ``values`` on ``grids`` (not-a-knot ends), at ``point``.

    The same spline as ``ca.interpolant(..., "bspline", ...)``, fitted one axis
    at a time: the collocation matrix of a tensor-product spline is the
    Kronecker product of the axes' matrices, so two small sparse solves give
    the coefficients that CasADi finds by LSQR on the whole grid, at a small
    fraction of its cost.
    """
    knots = [np.concatenate([np.full(4, g[0]), g[2:-2], np.full(4, g[-1])]) for g in grids]
    first, second = (ca.bspline_dual(list(g), [list(k)], [3], {}) for g, k in zip(grids, knots, strict=True))
    # values[i, j] = sum B1[i, a] C[a, b] B2[j, b], so C = B1^-1 values B2^-T.
    coefficients = ca.solve(first, ca.solve(second, ca.DM(values.T), "csparse").T, "csparse")
    return ca.bspline(point, ca.vec(coefficients).T, [list(k) for k in knots], [3, 3], 1, {})


def _columnwise(scalar: ca.Function):
    """Apply a function of one column to every column of its argument (``Function.map``)."""

    def apply(points):
        return scalar.map(points.shape[1])(points)

    return apply
