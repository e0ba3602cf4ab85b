"""Designated paths parametrized by normalized travelled distance ``s``.

A path is a chain of pieces of constant curvature (lines have curvature 0).
``s`` is the Cartesian arc length of the end-effector divided by the path
length, so ``s in [0, 1]``. :class:`JointPath` maps a path through an arm's
inverse kinematics to the exact joint path ``q(s)`` and its derivatives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .arm import Arm, quarter_turn, wrap_angle
from .types import ArrayLike, FloatArray

#: Turning angles below this (rad) are no corner: the points are collinear.
COLLINEAR_TURN = 1e-9


@dataclass(frozen=True)
class Piece:
    """A piece of constant signed curvature.

    Parameters
    ----------
    start : tuple of float
        Start point, length unit.
    direction : float
        Tangent direction at the start, counter-clockwise from +x, rad.
    curvature : float
        Signed curvature, 1/length unit (positive turns left).
    length : float
        Arc length, length unit, > 0.
    """

    start: tuple[float, float]
    direction: float
    curvature: float
    length: float

    def evaluate(self, u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Point, unit tangent and curvature vector at arc lengths ``u``, each shape (n, 2)."""
        u = np.asarray(u, dtype=float)
        count = u.shape
        return _on_pieces(
            np.broadcast_to(self.start, (*count, 2)),
            np.full(count, self.direction),
            np.full(count, self.curvature),
            u,
        )

    def radius_range(self, centre: FloatArray) -> tuple[float, float]:
        """Exact least and greatest distance from ``centre`` to this piece."""
        ends = self.evaluate(np.array([0.0, self.length]))[0]
        end_dist = np.hypot(*(ends - centre).T)
        lo, hi = float(end_dist.min()), float(end_dist.max())
        if self.curvature == 0.0:
            a, b = ends
            t = np.clip(np.dot(centre - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
            return float(np.hypot(*(a + t * (b - a) - centre))), hi
        # Otherwise the extremes are the piece's ends or the circle points on the line through both centres.
        circle = self._circle_centre()
        to_circle = circle - centre
        d = float(np.hypot(*to_circle))
        radius = 1.0 / abs(self.curvature)
        if d > 0.0 and self._sweeps(circle - radius * to_circle / d):
            lo = min(lo, abs(d - radius))
        if d > 0.0 and self._sweeps(circle + radius * to_circle / d):
            hi = max(hi, d + radius)
        return lo, hi

    def _circle_centre(self) -> FloatArray:
        """Centre of a curved piece's circle."""
        return np.asarray(self.start) + np.array([-np.sin(self.direction), np.cos(self.direction)]) / self.curvature

    def _sweeps(self, point: FloatArray) -> bool:
        """Whether a point of this curved piece's circle lies on the piece."""
        circle = self._circle_centre()
        start, radial = np.asarray(self.start) - circle, point - circle
        angle = np.arctan2(start[0] * radial[1] - start[1] * radial[0], np.dot(start, radial))
        swept = np.mod(np.sign(self.curvature) * angle, 2.0 * np.pi)
        return bool(swept <= abs(self.curvature) * self.length + 1e-12)


def _on_pieces(
    start: FloatArray, direction: FloatArray, curvature: FloatArray, u: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Point, unit tangent and curvature vector at arc length ``u`` along pieces of constant curvature.

    Parameters
    ----------
    start : ndarray, shape (n, 2)
        Each sample's piece start, length unit.
    direction, curvature, u : ndarray, shape (n,)
        Its start direction (rad), signed curvature (1/length unit) and the arc length along it.

    Returns
    -------
    point, tangent, curvature vector : ndarray, shape (n, 2)
    """
    heading = direction + curvature * u
    cos, sin = np.cos(heading), np.sin(heading)
    tangent = np.stack([cos, sin], axis=-1)
    normal = np.stack([-sin, cos], axis=-1)
    offset = u[..., None] * tangent
    curved = curvature != 0.0
    if curved.any():
        # Only the arcs: most paths are lines, and their samples need no second pair of sines.
        k, first = curvature[curved], direction[curved]
        turned = np.stack([sin[curved] - np.sin(first), np.cos(first) - cos[curved]], axis=-1)
        offset[curved] = turned / k[..., None]
    return start + offset, tangent, curvature[..., None] * normal


@dataclass(frozen=True)
class CartesianPath:
    """A designated path: a chain of pieces, parametrized by normalized arc length.

    Parameters
    ----------
    pieces : tuple of Piece
        Consecutive pieces, each starting where the previous one ends.
    corners : tuple of float
        ``s`` values of sharp corners (the tangent jumps there), sorted.
    kind : str
        The scenario's path type, for messages and plots.
    """

    pieces: tuple[Piece, ...]
    corners: tuple[float, ...] = ()
    kind: str = "line"
    _breaks: FloatArray = field(init=False, repr=False, compare=False)
    _table: tuple[FloatArray, FloatArray, FloatArray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        lengths = np.array([piece.length for piece in self.pieces])
        object.__setattr__(self, "_breaks", np.concatenate([[0.0], np.cumsum(lengths)]))
        # The pieces as arrays, so that a path of thousands of pieces evaluates in one vectorized step.
        table = (
            np.array([piece.start for piece in self.pieces], dtype=float),
            np.array([piece.direction for piece in self.pieces], dtype=float),
            np.array([piece.curvature for piece in self.pieces], dtype=float),
        )
        object.__setattr__(self, "_table", table)

    @property
    def length(self) -> float:
        """Total arc length, length unit."""
        return float(self._breaks[-1])

    @property
    def joints(self) -> FloatArray:
        """``s`` values where one piece meets the next (curvature may jump there), shape (n_pieces - 1,)."""
        return self._breaks[1:-1] / self.length

    def evaluate(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position and its first two derivatives with respect to ``s``.

        Parameters
        ----------
        s : array_like, shape (n,)
            Normalized travelled distance, clipped to [0, 1].

        Returns
        -------
        p, dp, ddp : ndarray, shape (n, 2)
            ``p(s)``, ``dp/ds`` (length unit) and ``d2p/ds2`` (length unit).
        """
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, 1.0)
        arc = s * self.length
        index = np.clip(np.searchsorted(self._breaks, arc, side="right") - 1, 0, len(self.pieces) - 1)
        starts, directions, curvatures = self._table
        p, tangent, normal = _on_pieces(starts[index], directions[index], curvatures[index], arc - self._breaks[index])
        return p, tangent * self.length, normal * self.length**2

    def points(self, s: FloatArray) -> FloatArray:
        """Positions at ``s``, shape (n, 2)."""
        return self.evaluate(s)[0]

    def curvature_at(self, s: FloatArray) -> FloatArray:
        """Signed curvature of the piece at each ``s`` (the later piece at a joint, as :meth:`evaluate`), shape (n,),
        1/length unit."""
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, 1.0)
        index = np.clip(np.searchsorted(self._breaks, s * self.length, side="right") - 1, 0, len(self.pieces) - 1)
        return self._table[2][index]

    def radius_range(self, centre: FloatArray) -> tuple[float, float]:
        """Exact least and greatest distance from ``centre`` to the path."""
        ranges = np.array([piece.radius_range(np.asarray(centre, dtype=float)) for piece in self.pieces])
        return float(ranges[:, 0].min()), float(ranges[:, 1].max())


def line_path(start: ArrayLike, end: ArrayLike) -> CartesianPath:
    """Straight segment from ``start`` to ``end`` (distinct points)."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    delta = end - start
    length = float(np.hypot(*delta))
    if length <= 0.0:
        raise ValueError("a line path needs two distinct points")
    return CartesianPath((Piece(_point(start), float(np.arctan2(delta[1], delta[0])), 0.0, length),), kind="line")


def arc_path(start: ArrayLike, via: ArrayLike, end: ArrayLike) -> CartesianPath:
    """The circular arc from ``start`` through ``via`` to ``end`` (not collinear)."""
    a, b, c = (np.asarray(v, dtype=float) for v in (start, via, end))
    turn = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    scale = max(np.hypot(*(b - a)), np.hypot(*(c - a)), np.hypot(*(c - b)))
    if abs(turn) <= 1e-12 * scale * scale:
        raise ValueError("the three points of an arc are collinear")
    # Circumcentre from the perpendicular bisectors.
    d = 2.0 * (a[0] * (b[1] - c[1]) + b[0] * (c[1] - a[1]) + c[0] * (a[1] - b[1]))
    sq = [np.dot(v, v) for v in (a, b, c)]
    centre = np.array(
        [
            (sq[0] * (b[1] - c[1]) + sq[1] * (c[1] - a[1]) + sq[2] * (a[1] - b[1])) / d,
            (sq[0] * (c[0] - b[0]) + sq[1] * (a[0] - c[0]) + sq[2] * (b[0] - a[0])) / d,
        ]
    )
    radius = float(np.hypot(*(a - centre)))
    orientation = 1.0 if turn > 0 else -1.0  # +1: counter-clockwise from start through via to end
    start_angle = np.arctan2(*(a - centre)[::-1])
    end_angle = np.arctan2(*(c - centre)[::-1])
    sweep = np.mod(orientation * (end_angle - start_angle), 2.0 * np.pi)
    direction = start_angle + orientation * np.pi / 2.0
    return CartesianPath((Piece(_point(a), float(direction), orientation / radius, radius * float(sweep)),), kind="arc")


def polyline_path(points: FloatArray, blend: float = 0.0) -> CartesianPath:
    """Straight segments through ``points``, inner corners blended by arcs of radius ``blend``.

    Collinear inner points are no corner: each run of segments between
    corners becomes one straight piece, so a line given as many points costs
    what a line costs (every piece joint is a grid point of the time law),
    and a blend need only fit on the whole run.

    Parameters
    ----------
    points : array_like, shape (m, 2)
        At least two points, no two consecutive equal, length unit.
    blend : float
        Blend radius, length unit; 0 keeps sharp corners (the arm rests there).

    Raises
    ------
    ValueError
        If consecutive points coincide, a blend does not fit on the straight
        stretch between its corners, or a blended corner turns back on itself.
    """
    pts = np.asarray(points, dtype=float)
    seg = np.diff(pts, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    if np.any(seg_len <= 0.0):
        raise ValueError(f"points {int(np.argmin(seg_len))} and {int(np.argmin(seg_len)) + 1} are equal")
    direction = np.arctan2(seg[:, 1], seg[:, 0])
    keep, corner = _straight_runs(direction, np.abs(wrap_angle(np.diff(direction))) > COLLINEAR_TURN)
    return _polyline_pieces(pts, keep, corner, blend)


def _straight_runs(direction: FloatArray, is_corner: NDArray[np.bool_]) -> tuple[NDArray[np.intp], NDArray[np.bool_]]:
    """Points that end the straight runs of a polyline, and which of the inner ones are corners.

    A run also ends where its segments have turned by more than
    :data:`COLLINEAR_TURN` in all from its first one, so that many nearly
    collinear points cannot bend the merged piece away from them; such an end
    is no corner.

    Parameters
    ----------
    direction : ndarray, shape (n,)
        Direction of each segment, rad.
    is_corner : ndarray of bool, shape (n - 1,)
        Whether the turn at each inner point exceeds :data:`COLLINEAR_TURN`.

    Returns
    -------
    keep : ndarray of int, shape (r + 1,)
        Indices of the points kept, first and last included.
    corner : ndarray of bool, shape (r - 1,)
        Whether each kept inner point is a corner.
    """
    keep, corner = [0], []
    run_direction = float(direction[0])
    for k, (heading, turns) in enumerate(zip(direction[1:].tolist(), is_corner.tolist(), strict=True), start=1):
        if turns or abs(math.remainder(heading - run_direction, 2.0 * math.pi)) > COLLINEAR_TURN:
            keep.append(k)
            corner.append(turns)
            run_direction = heading
    keep.append(len(direction))
    return np.asarray(keep), np.asarray(corner, dtype=bool)


def _polyline_pieces(
    points: FloatArray, keep: NDArray[np.intp], is_corner: NDArray[np.bool_], blend: float
) -> CartesianPath:
    """Pieces of the polyline through ``points[keep]`` (shape (r + 1, 2)), corners where ``is_corner`` says."""
    pts = points[keep]
    seg = np.diff(pts, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    direction = np.arctan2(seg[:, 1], seg[:, 0])
    turn = wrap_angle(np.diff(direction))  # signed, counter-clockwise positive
    if blend > 0.0 and np.any(is_corner & (np.abs(turn) >= np.pi - 1e-9)):
        raise ValueError("a blended corner turns back on itself (180 degrees)")
    tangent = np.where(is_corner, blend * np.tan(np.abs(turn) / 2.0), 0.0)
    trim = np.concatenate([[0.0], tangent]), np.concatenate([tangent, [0.0]])
    straight = seg_len - trim[0] - trim[1]
    if np.any(straight < -1e-9 * seg_len):
        bad = int(np.argmin(straight))
        raise ValueError(
            f"blend {blend} does not fit on the straight stretch from point {keep[bad]} to point {keep[bad + 1]} "
            f"(length {seg_len[bad]:.6g})"
        )
    pieces: list[Piece] = []
    corner_arcs: list[float] = []
    travelled = 0.0
    for k in range(len(seg)):
        start = pts[k] + trim[0][k] * seg[k] / seg_len[k]
        if straight[k] > 1e-12 * seg_len[k]:
            pieces.append(Piece(_point(start), float(direction[k]), 0.0, float(straight[k])))
            travelled += float(straight[k])
        if k < len(turn) and is_corner[k]:
            if blend > 0.0:
                arc_start = pts[k + 1] - tangent[k] * seg[k] / seg_len[k]
                arc_len = blend * abs(float(turn[k]))
                pieces.append(Piece(_point(arc_start), float(direction[k]), float(np.sign(turn[k])) / blend, arc_len))
                travelled += arc_len
            else:
                corner_arcs.append(travelled)
    return CartesianPath(tuple(pieces), tuple(c / travelled for c in corner_arcs), kind="polyline")


@dataclass(frozen=True)
class JointPath:
    """An arm following a designated path: the exact joint path ``q(s)``.

    Parameters
    ----------
    arm : Arm
    path : CartesianPath
    """

    arm: Arm
    path: CartesianPath
    _reference: FloatArray = field(init=False, repr=False, compare=False)

    #: Samples of the unwrapped joint-1 angle used to keep ``q(s)`` continuous.
    REFERENCE_SAMPLES = 2049

    def __post_init__(self) -> None:
        s = np.linspace(0.0, 1.0, self.REFERENCE_SAMPLES)
        theta1 = self.arm.inverse(self.path.points(s))[:, 0]
        object.__setattr__(self, "_reference", np.unwrap(theta1))

    @property
    def corners(self) -> tuple[float, ...]:
        """``s`` values where the arm must rest (sharp corners)."""
        return self.path.corners

    def evaluate(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Joint path and its derivatives.

        Parameters
        ----------
        s : array_like, shape (n,)

        Returns
        -------
        q, dq, ddq : ndarray, shape (n, 2)
            ``q(s)`` in rad (continuous along the path), ``dq/ds`` and
            ``d2q/ds2`` in rad. At a sharp corner the one-sided derivative
            after the corner is returned.
        """
        q, dq, ddq, _ = self._derivatives(s, third=False)
        return q, dq, ddq

    def evaluate_with_third(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """:meth:`evaluate` and ``d3q/ds3`` (shape (n, 2), rad), exact: the jerk-limited laws' geometry.

        The tip is ``l1 e(phi_1) + l2 e(phi_2)`` with ``phi_1 = q_1`` and
        ``phi_2 = q_1 + q_2`` (plus constant headings), ``de/dphi = f`` and
        ``df/dphi = -e``. Differentiating ``p'' = J q'' - l1 e1 phi_1'^2 - l2
        e2 phi_2'^2`` once more gives ``J q''' = p''' + l1 (3 e1 phi_1'
        phi_1'' + f1 phi_1'^3) + l2 (3 e2 phi_2' phi_2'' + f2 phi_2'^3)``, and
        on a piece of constant curvature ``kappa`` the path's own third
        derivative is ``-(kappa L)^2 p'``.
        """
        q, dq, ddq, dddq = self._derivatives(s, third=True)
        assert dddq is not None
        return q, dq, ddq, dddq

    def _derivatives(self, s: FloatArray, third: bool) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
        """``q`` and its derivatives in ``s`` by the chain rule through the Jacobian (the third only if ``third``)."""
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, 1.0)
        p, dp, ddp = self.path.evaluate(s)
        q = self._joints_at(s, p)
        first, second = units = self.arm.link_units(q)
        solve = _solver_2x2(self.arm.jacobian(q, units))
        dq = solve(dp)
        l1, l2 = self.arm.links
        rate1, rate2 = dq[:, :1], dq[:, :1] + dq[:, 1:]
        centripetal = -l1 * first * rate1**2 - l2 * second * rate2**2
        ddq = solve(ddp - centripetal)
        if not third:
            return q, dq, ddq, None
        dddp = -((self.path.curvature_at(s) * self.path.length) ** 2)[:, None] * dp
        bend1, bend2 = ddq[:, :1], ddq[:, :1] + ddq[:, 1:]
        links = l1 * (3.0 * first * rate1 * bend1 + quarter_turn(first) * rate1**3)
        links = links + l2 * (3.0 * second * rate2 * bend2 + quarter_turn(second) * rate2**3)
        return q, dq, ddq, solve(dddp + links)

    def positions(self, s: ArrayLike) -> FloatArray:
        """``q(s)``, shape (n, 2), rad (no derivatives: the chart's hot path)."""
        along = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, 1.0)
        return self._joints_at(along, self.path.points(along))

    def _joints_at(self, s: FloatArray, tips: FloatArray) -> FloatArray:
        """Inverse kinematics of ``tips`` with ``theta1`` unwrapped to stay continuous along ``s``."""
        q = self.arm.inverse(tips)
        reference = np.interp(s, np.linspace(0.0, 1.0, self.REFERENCE_SAMPLES), self._reference)
        q[:, 0] += 2.0 * np.pi * np.round((reference - q[:, 0]) / (2.0 * np.pi))
        return q


def _solver_2x2(matrices: FloatArray):
    """``v (n, 2) -> M^-1 v`` for 2 x 2 matrices ``M`` (n, 2, 2), by the adjugate (batched LAPACK is slower here)."""
    a, b, c, d = matrices[:, 0, 0], matrices[:, 0, 1], matrices[:, 1, 0], matrices[:, 1, 1]
    determinant = a * d - b * c
    rows = (d / determinant, -b / determinant), (-c / determinant, a / determinant)

    def solve(v: FloatArray) -> FloatArray:
        return np.stack([first * v[:, 0] + second * v[:, 1] for first, second in rows], axis=-1)

    return solve


def _point(p: FloatArray) -> tuple[float, float]:
    return float(p[0]), float(p[1])
