"""Obstacles and their virtual obstacles for a two-link arm (seed, Sections 2-3).

The virtual obstacle ``V(A)`` of an obstacle ``A`` is the set of end-effector
positions ``X`` at which the arm touches ``A`` (seed eq. (3)). Theorem 1 makes
``X in V(A)`` the same as "the arm at ``X`` touches ``A``"; Theorem 2 makes
``V`` of a union the union of the ``V``; Theorem 3 lets the boundary stand for
the whole obstacle. For a point obstacle the seed gives ``V(p)`` explicitly in
five cases, implemented in :func:`point_virtual_obstacle`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .arm import Arm, unit
from .geometry import point_segment_distance, signed_segment_distance
from .types import ArrayLike, FloatArray


@dataclass(frozen=True)
class Obstacle:
    """A static obstacle: core segments grown by a radius, optionally a filled polygon.

    Every supported shape is of this form: a point is a zero-length core, a
    disc a zero-length core grown by its radius, a segment one core, a
    polygon its edges with ``filled`` set. Robot links are capsules, the same
    shape again.

    Parameters
    ----------
    kind : str
        ``"point"``, ``"segment"``, ``"polygon"``, ``"disc"`` or ``"links"``.
    cores : ndarray, shape (..., m, 2, 2)
        ``m`` core segments (end points ``[k, 0]`` and ``[k, 1]``); leading
        dimensions form a batch of obstacles that broadcast in queries.
    grow : float
        Radius added around the cores, length unit.
    filled : bool
        Whether the polygon bounded by the cores belongs to the obstacle.
    """

    kind: str
    cores: FloatArray
    grow: float = 0.0
    filled: bool = False

    def segment_distance(self, a: FloatArray, b: FloatArray) -> FloatArray:
        """Distance from segments ``[a, b]`` to the obstacle, 0 where they touch it.

        Parameters
        ----------
        a, b : ndarray, shape (..., 2)
            Segment ends; their leading dimensions broadcast against the
            obstacle batch.

        Returns
        -------
        ndarray, shape (...)
            Gap between the segment and the obstacle surface, clipped at 0.
        """
        return np.maximum(self.signed_segment_distance(a, b), 0.0)

    def signed_segment_distance(self, a: FloatArray, b: FloatArray) -> FloatArray:
        """Signed core separation minus ``grow``: negative when the segment enters the grown cores.

        A segment crossing a core counts minus its penetration depth (see
        :func:`~coordchart.chart.geometry.signed_segment_distance`), so even with
        ``grow = 0`` a crossing is negative, not a touch.
        """
        a_ = np.asarray(a, dtype=float)[..., None, :]
        b_ = np.asarray(b, dtype=float)[..., None, :]
        core = signed_segment_distance(a_, b_, self.cores[..., 0, :], self.cores[..., 1, :]).min(axis=-1)
        gap = core - self.grow
        if self.filled:
            gap = np.where(self.contains(np.asarray(a, dtype=float)), np.minimum(gap, 0.0), gap)
        return gap

    def contains(self, points: FloatArray) -> NDArray[np.bool_]:
        """Whether points (shape (..., 2)) lie in the obstacle."""
        pts = np.asarray(points, dtype=float)
        near = point_segment_distance(pts[..., None, :], self.cores[..., 0, :], self.cores[..., 1, :]).min(axis=-1)
        inside = near <= self.grow
        if self.filled:
            inside = inside | _inside_polygon(pts, self.cores[..., 0, :])
        return inside

    def boundary(self, samples: int = 200) -> FloatArray:
        """Points sampled on the obstacle's boundary, shape (n, 2) (unbatched obstacles)."""
        cores = self.cores.reshape(-1, 2, 2)
        t = np.linspace(0.0, 1.0, max(samples // len(cores), 2))[:, None]
        if self.grow == 0.0:
            return np.concatenate([c[0] + t * (c[1] - c[0]) for c in cores])
        ring = self.grow * unit(np.linspace(-np.pi, np.pi, samples, endpoint=False))
        candidates = np.concatenate([c[0] + t * (c[1] - c[0]) for c in cores])[:, None, :] + ring[None]
        candidates = candidates.reshape(-1, 2)
        distance = point_segment_distance(candidates[:, None, :], cores[None, :, 0], cores[None, :, 1]).min(axis=1)
        return candidates[distance >= self.grow * (1.0 - 1e-9)]


def _inside_polygon(points: FloatArray, vertices: FloatArray) -> NDArray[np.bool_]:
    """Even-odd rule; ``vertices`` shape (..., m, 2), ``points`` shape (..., 2)."""
    x, y = points[..., 0:1], points[..., 1:2]
    xi, yi = vertices[..., 0], vertices[..., 1]
    xj, yj = np.roll(xi, 1, axis=-1), np.roll(yi, 1, axis=-1)
    crosses = (yi > y) != (yj > y)
    x_at = (xj - xi) * (y - yi) / np.where(yj != yi, yj - yi, 1.0) + xi
    return (np.count_nonzero(crosses & (x < x_at), axis=-1) % 2) == 1


def point_obstacle(at: ArrayLike) -> Obstacle:
    """A point obstacle at ``at`` (shape (2,))."""
    p = np.asarray(at, dtype=float)
    return Obstacle("point", np.array([[p, p]]))


def segment_obstacle(start: ArrayLike, end: ArrayLike) -> Obstacle:
    """A straight-line obstacle from ``start`` to ``end``."""
    return Obstacle("segment", np.array([[start, end]], dtype=float))


def disc_obstacle(centre: ArrayLike, radius: float) -> Obstacle:
    """A disc obstacle."""
    c = np.asarray(centre, dtype=float)
    return Obstacle("disc", np.array([[c, c]]), grow=float(radius))


def polygon_obstacle(points: ArrayLike) -> Obstacle:
    """A filled polygon obstacle with vertices ``points`` (shape (m, 2), m >= 3)."""
    pts = np.asarray(points, dtype=float)
    return Obstacle("polygon", np.stack([pts, np.roll(pts, -1, axis=0)], axis=1), filled=True)


def links_obstacle(arm: Arm, q: FloatArray, grow: float) -> Obstacle:
    """An arm's two links at configurations ``q`` (shape (..., 2)) as a batch of obstacles."""
    (base, elbow), (_, tip) = arm.link_segments(q)
    cores = np.stack([np.stack([base, elbow], axis=-2), np.stack([elbow, tip], axis=-2)], axis=-3)
    return Obstacle("links", cores, grow=float(grow))


@dataclass(frozen=True)
class VirtualObstacle:
    """``V(A)`` of an obstacle ``A`` for an arm (seed eq. (3), Theorems 1-3).

    Parameters
    ----------
    arm : Arm
        The arm whose end-effector positions are classified. Its capsule
        radius counts: the arm touches ``A`` when a link surface reaches it.
    obstacle : Obstacle
    """

    arm: Arm
    obstacle: Obstacle

    def gap_at_joints(self, q: FloatArray) -> FloatArray:
        """Signed gap between the arm at ``q`` (shape (..., 2)) and the obstacle.

        Negative exactly when the end-effector position lies in ``V(A)``
        (Theorem 1), shape (...). Leading dimensions of ``q`` broadcast against
        the obstacle batch.
        """
        (base, elbow), (_, tip) = self.arm.link_segments(q)
        gap = np.minimum(
            self.obstacle.signed_segment_distance(base, elbow),
            self.obstacle.signed_segment_distance(elbow, tip),
        )
        return gap - self.arm.radius

    def gap(self, tip: FloatArray) -> FloatArray:
        """:meth:`gap_at_joints` at end-effector positions ``tip`` (shape (..., 2))."""
        return self.gap_at_joints(self.arm.inverse(tip))

    def contains(self, tip: FloatArray, tolerance: float = 1e-9) -> NDArray[np.bool_]:
        """Whether end-effector positions lie in ``V(A)``; touching within ``tolerance`` (length unit) counts.

        The tolerance lets the thin ``V(p)`` of a point or a segment be tested at all.
        """
        return self.gap(tip) <= tolerance

    def boundary_curves(self, samples: int = 120, points_per_curve: int = 60) -> list[FloatArray]:
        """``V(B)`` as the union of ``V(p)`` over boundary points ``p`` (Theorems 2 and 3).

        Returns
        -------
        list of ndarray, shape (n, 2)
            The explicit curves of :func:`point_virtual_obstacle` for each
            sampled boundary point; together they sweep ``V(A)``.
        """
        curves: list[FloatArray] = []
        for p in self.obstacle.boundary(samples):
            curves.extend(point_virtual_obstacle(self.arm, p, points_per_curve).curves)
        return curves


@dataclass(frozen=True)
class PointVirtualObstacle:
    """The explicit ``V(p)`` of a point obstacle.

    Parameters
    ----------
    case : int
        The seed's case: 1 ``r_p = 0``; 2 only link 1 can touch; 3 both
        links; 4 only link 2; 5 ``r_p > l1 + l2`` (empty). For ``l1 <= l2``
        the case is named by which links can touch, the same way.
    curves : tuple of ndarray, shape (n, 2)
        World-frame curves whose union is ``V(p)``: the half circle of eq.
        (4)-(5) when link 1 can touch, the curve of eq. (6) when link 2 can.
    everywhere : bool
        ``True`` in case 1: the whole workspace is ``V(p)``.
    """

    case: int
    curves: tuple[FloatArray, ...]
    everywhere: bool = False


def point_case(arm: Arm, p: FloatArray) -> int:
    """The seed's case (1-5) of a point obstacle ``p`` (world frame, shape (2,))."""
    r_p = float(arm.to_arm_frame(np.asarray(p, dtype=float))[0])
    link1, link2 = _touching_links(arm, r_p)
    if r_p == 0.0:
        return 1
    if not (link1 or link2):
        return 5
    return 3 if (link1 and link2) else (2 if link1 else 4)


def _touching_links(arm: Arm, r_p: float) -> tuple[bool, bool]:
    """Whether link 1 and link 2 can touch a point at distance ``r_p`` from the base."""
    l1, l2 = arm.links
    # Relative slack so that a point exactly at the elbow's reach (r_p = l1) keeps its half circle.
    slack = 1e-12 * (l1 + l2)
    return r_p <= l1 + slack, abs(r_p - l1) <= l2 + slack


def link1_tips(arm: Arm, p: FloatArray, theta2: FloatArray) -> FloatArray:
    """Tips of the arm whose link 1 passes through ``p`` (``theta1 = theta_p``), for each ``theta2``.

    The half circle of eqs. (4)-(5); shape ``theta2.shape + (2,)``.
    """
    theta_p = float(arm.to_arm_frame(np.asarray(p, dtype=float))[1])
    elbow = arm.base_array + arm.links[0] * unit(arm.heading + theta_p)
    return elbow + arm.links[1] * unit(arm.heading + theta_p + np.asarray(theta2, dtype=float))


def link2_tips(arm: Arm, p: FloatArray, lam: FloatArray) -> FloatArray:
    """Tips of the arm whose link 2 passes through ``p`` at distance ``lam`` from the elbow (eq. (6)).

    The law of cosines in the triangle base-elbow-``p`` gives the angle
    ``delta`` between ``op`` and link 1, ``cos delta = (r_p^2 + l1^2 - lam^2) / (2 r_p l1)``,
    evaluated as ``sin^2(delta / 2) = (lam^2 - (r_p - l1)^2) / (4 r_p l1)``
    (``lam = l2`` gives the seed's ``theta_r``); the elbow branch fixes its
    side. Shape ``lam.shape + (2,)``.
    """
    l1, l2 = arm.links
    r_p, theta_p = (float(v) for v in arm.to_arm_frame(np.asarray(p, dtype=float)))
    lam = np.asarray(lam, dtype=float)
    # Half-angle form of the same law: no cancellation when p is near the elbow (lam -> |r_p - l1|).
    gap = r_p - l1
    delta = 2.0 * np.arcsin(np.sqrt(np.clip((lam - gap) * (lam + gap) / (4.0 * r_p * l1), 0.0, 1.0)))
    # The elbow branch fixes on which side of op link 1 lies (theta2 <= 0 for elbow = -1).
    elbows = arm.base_array + l1 * unit(arm.heading + theta_p - arm.elbow * delta)
    toward = np.asarray(p, dtype=float) - elbows
    return elbows + l2 * toward / np.hypot(toward[..., 0], toward[..., 1])[..., None]


def point_virtual_obstacle(arm: Arm, p: FloatArray, samples: int = 181) -> PointVirtualObstacle:
    """Explicit ``V(p)`` for a point obstacle (seed Section 3, five cases).

    Link 1 touches ``p`` only when ``theta1 = theta_p``; the tip then sweeps the
    half circle of radius ``l2`` about the elbow ``l1 * u(theta_p)`` that the
    elbow branch allows (eqs. (4)-(5)). Link 2 touches ``p`` for
    ``theta1 = theta_p + delta`` with ``0 <= delta <= theta_r`` (the sign of
    ``delta`` follows the elbow branch), where
    ``cos theta_r = (r_p^2 + l1^2 - l2^2) / (2 r_p l1)``; the tip is then at
    ``E + l2 (p - E) / |p - E|`` (eq. (6), corrected from the OCR). The curve
    is sampled by ``|p - E|``, from ``|r_p - l1|`` (``delta = 0``) to ``l2``
    (``delta = theta_r``).

    Parameters
    ----------
    arm : Arm
    p : ndarray, shape (2,)
        World position of the point obstacle.
    samples : int
        Points per curve.

    Returns
    -------
    PointVirtualObstacle
    """
    l1, l2 = arm.links
    r_p = float(arm.to_arm_frame(np.asarray(p, dtype=float))[0])
    case = point_case(arm, p)
    if case == 1:
        return PointVirtualObstacle(1, (), everywhere=True)
    link1, link2 = _touching_links(arm, r_p)
    curves: list[FloatArray] = []
    if link1:
        curves.append(link1_tips(arm, p, arm.elbow * np.linspace(0.0, np.pi, samples)))
    if link2:
        # delta grows like sqrt(lam - lam_min), so lam is spaced quadratically to keep the points even.
        lam_min, lam_max = max(abs(r_p - l1), 1e-9 * l1), min(l2, r_p + l1)
        curves.append(link2_tips(arm, p, lam_min + (lam_max - lam_min) * np.linspace(0.0, 1.0, samples) ** 2))
    return PointVirtualObstacle(case, tuple(curves))
