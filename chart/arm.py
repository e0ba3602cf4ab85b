"""SCARA arm model in the seed paper's convention.

Angles are measured clockwise from the +y axis. With ``q = (theta1, theta2)``,
base ``b`` and ``a1 = heading + theta1``::

    elbow = b + l1 * (sin a1, cos a1)
    tip   = elbow + l2 * (sin(a1 + theta2), cos(a1 + theta2))

``elbow = -1`` is the seed's branch ``theta2 in [-pi, 0]``; ``+1`` its mirror.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .types import ArrayLike, FloatArray


def unit(angle: ArrayLike) -> FloatArray:
    """Unit vectors at clockwise-from-+y angles, shape ``angle.shape + (2,)``."""
    angle = np.asarray(angle, dtype=float)
    return np.stack([np.sin(angle), np.cos(angle)], axis=-1)


def quarter_turn(units: FloatArray) -> FloatArray:
    """Derivative of :func:`unit` with respect to the angle, from the unit vectors themselves, same shape."""
    return np.stack([units[..., 1], -units[..., 0]], axis=-1)


def clockwise_angle(vector: FloatArray) -> FloatArray:
    """Clockwise angle from +y of vectors of shape (..., 2), in (-pi, pi]."""
    return np.arctan2(vector[..., 0], vector[..., 1])


@dataclass(frozen=True)
class Arm:
    """A two-link SCARA arm.

    Parameters
    ----------
    name : str
        Label used in messages (``"robot1"``).
    base : tuple of float
        Joint-1 axis in the world frame, length unit.
    links : tuple of float
        ``(l1, l2)``, both > 0.
    heading : float
        Clockwise rotation of the arm's zero direction, rad.
    radius : float
        Capsule radius of both links, length unit.
    elbow : int
        -1 (``theta2 in [-pi, 0]``) or +1 (``theta2 in [0, pi]``).
    velocity_limit, acceleration_limit : tuple of float
        Per joint, rad/s and rad/s^2.
    jerk_limit : tuple of float or None
        Optional per joint, rad/s^3: when given, the exported motion is jerk-limited
        (:mod:`coordchart.schedule.planning.jerk`).
    joint_limits : tuple of (lo, hi) pairs or None
        Optional position limits per joint, rad.
    joint_names : tuple of str
        The joints' names in exported ROS messages; empty (the default) means
        ``NAME_joint1``, ``NAME_joint2``.
    """

    name: str
    base: tuple[float, float]
    links: tuple[float, float]
    heading: float = 0.0
    radius: float = 0.0
    elbow: int = -1
    velocity_limit: tuple[float, float] = (1.0, 1.0)
    acceleration_limit: tuple[float, float] = (1.0, 1.0)
    jerk_limit: tuple[float, float] | None = None
    joint_limits: tuple[tuple[float, float], tuple[float, float]] | None = None
    joint_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.joint_names:
            # A frozen dataclass sets its own derived default through object.__setattr__.
            object.__setattr__(self, "joint_names", (f"{self.name}_joint1", f"{self.name}_joint2"))

    @property
    def base_array(self) -> FloatArray:
        """Base position, shape (2,)."""
        return np.asarray(self.base, dtype=float)

    @property
    def reach(self) -> tuple[float, float]:
        """Inner and outer radius ``(|l1 - l2|, l1 + l2)`` of the workspace annulus."""
        l1, l2 = self.links
        return abs(l1 - l2), l1 + l2

    @property
    def link_speed_limit(self) -> float:
        """Fastest any point of the links can move within the velocity limits, length unit / s.

        A point of link 1 moves at most ``l1 |qd1|``; one of link 2 at most ``(l1 + l2) |qd1| + l2 |qd2|``.
        """
        l1, l2 = self.links
        return float((l1 + l2) * self.velocity_limit[0] + l2 * self.velocity_limit[1])

    def forward(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Elbow and tip positions.

        Parameters
        ----------
        q : ndarray, shape (..., 2)
            Joint angles, rad.

        Returns
        -------
        elbow, tip : ndarray, shape (..., 2)
            World positions, length unit.
        """
        l1, l2 = self.links
        first, second = self.link_units(q)
        elbow = self.base_array + l1 * first
        tip = elbow + l2 * second
        return elbow, tip

    def link_units(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Unit vectors along both links, each shape (..., 2), for joint angles ``q`` (..., 2), rad."""
        q = np.asarray(q, dtype=float)
        a1 = self.heading + q[..., 0]
        return unit(a1), unit(a1 + q[..., 1])

    def inverse(self, tip: FloatArray) -> FloatArray:
        """Joint angles placing the tip at ``tip`` on this arm's elbow branch.

        Parameters
        ----------
        tip : ndarray, shape (..., 2)
            World positions inside the reach annulus.

        Returns
        -------
        ndarray, shape (..., 2)
            ``theta1`` wrapped to (-pi, pi], ``theta2`` in the elbow branch.
        """
        l1, l2 = self.links
        rel = np.asarray(tip, dtype=float) - self.base_array
        r2 = np.einsum("...i,...i->...", rel, rel)
        cos_t2 = np.clip((r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2), -1.0, 1.0)
        theta2 = self.elbow * np.arccos(cos_t2)
        offset = np.arctan2(l2 * np.sin(theta2), l1 + l2 * np.cos(theta2))
        theta1 = wrap_angle(clockwise_angle(rel) - offset - self.heading)
        return np.stack([theta1, theta2], axis=-1)

    def jacobian(self, q: FloatArray, units: tuple[FloatArray, FloatArray] | None = None) -> FloatArray:
        """Tip Jacobian ``d tip / d q``, shape (..., 2, 2) (rows x, y; columns joints).

        ``units`` are :meth:`link_units` of ``q``, if the caller has them already.
        """
        first, second = self.link_units(q) if units is None else units
        l1, l2 = self.links
        d12 = l2 * quarter_turn(second)
        d1 = l1 * quarter_turn(first) + d12
        return np.stack([d1, d12], axis=-1)

    def link_segments(self, q: FloatArray) -> tuple[tuple[FloatArray, FloatArray], tuple[FloatArray, FloatArray]]:
        """The two link segments ``((base, elbow), (elbow, tip))``, each end shape (..., 2)."""
        elbow, tip = self.forward(q)
        base = np.broadcast_to(self.base_array, elbow.shape)
        return (base, elbow), (elbow, tip)

    def to_arm_frame(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Polar coordinates ``(r, theta)`` of world points in the arm's frame.

        ``theta`` is clockwise from the arm's zero direction, in (-pi, pi],
        the seed's ``(r_p, theta_p)`` of Fig. 2.
        """
        rel = np.asarray(points, dtype=float) - self.base_array
        return np.hypot(rel[..., 0], rel[..., 1]), wrap_angle(clockwise_angle(rel) - self.heading)


def wrap_angle(angle: FloatArray) -> FloatArray:
    """Wrap angles to (-pi, pi]."""
    wrapped = np.mod(np.asarray(angle, dtype=float) + np.pi, 2.0 * np.pi) - np.pi
    return np.where(wrapped <= -np.pi, wrapped + 2.0 * np.pi, wrapped)
