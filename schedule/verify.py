"""Independent verification of a sampled schedule before it is returned or written.

Nothing here reuses the planner's geometry: forward kinematics is written
again from the scenario contract, and link distances use the closest-point
(clamped parameter) method rather than the chart's end-point/crossing test.
Velocities and accelerations are finite differences of the exported
positions, not the planner's analytic values.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from chart.scenario import Scenario
from schedule.motion import Trajectory

FloatArray = NDArray[np.float64]

#: Finite differences of positions sampled at ``dt`` may exceed a limit by this share (their own error).
LIMIT_TOLERANCE = 1e-3
#: Largest allowed distance between the forward-kinematics tip and the designated path, relative to its length.
PATH_TOLERANCE = 1e-7
#: Exported and finite-difference velocities may differ by this share of the limit.
CONSISTENCY_TOLERANCE = 2e-2


@dataclass(frozen=True)
class Verification:
    """Outcome of :func:`verify_trajectory`.

    Parameters
    ----------
    passed : bool
    failures : tuple of str
        One sentence per failed check.
    min_clearance : float
        Least distance between link surfaces over the samples, length unit.
    velocity_ratio, acceleration_ratio : float
        Largest finite-difference joint velocity / acceleration over its limit.
    path_error : float
        Largest tip distance from the designated path point, length unit.
    """

    passed: bool
    failures: tuple[str, ...] = field(default_factory=tuple)
    min_clearance: float = float("nan")
    velocity_ratio: float = float("nan")
    acceleration_ratio: float = float("nan")
    path_error: float = float("nan")

    def as_dict(self) -> dict:
        """JSON-ready figures."""
        return {
            "passed": self.passed,
            "failures": list(self.failures),
            "min_clearance": self.min_clearance,
            "velocity_ratio": self.velocity_ratio,
            "acceleration_ratio": self.acceleration_ratio,
            "path_error": self.path_error,
        }


def _forward(base: FloatArray, heading: float, links: tuple[float, float], q: FloatArray) -> tuple[FloatArray, ...]:
    """Base, elbow and tip of one arm for joint rows ``q`` (n, 2): the contract's formula."""
    a1 = heading + q[:, 0]
    a12 = a1 + q[:, 1]
    elbow = np.column_stack([base[0] + links[0] * np.sin(a1), base[1] + links[0] * np.cos(a1)])
    tip = np.column_stack([elbow[:, 0] + links[1] * np.sin(a12), elbow[:, 1] + links[1] * np.cos(a12)])
    return np.broadcast_to(base, elbow.shape), elbow, tip


def _closest_distance(p0: FloatArray, p1: FloatArray, r0: FloatArray, r1: FloatArray) -> FloatArray:
    """Least distance between segments [p0, p1] and [r0, r1], rows (n, 2), by clamped closest points."""
    d1, d2, w = p1 - p0, r1 - r0, p0 - r0
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    b = np.einsum("ij,ij->i", d1, d2)
    c = np.einsum("ij,ij->i", d1, w)
    f = np.einsum("ij,ij->i", d2, w)
    denom = a * e - b * b
    s = np.where(denom > 1e-12 * a * e, np.clip((b * f - c * e) / np.where(denom > 0, denom, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / e
    # Clamp t, then recompute s for the clamped t (the standard two-step clamp).
    t_clamped = np.clip(t, 0.0, 1.0)
    s = np.where(t != t_clamped, np.clip((b * t_clamped - c) / a, 0.0, 1.0), s)
    gap = (p0 + s[:, None] * d1) - (r0 + t_clamped[:, None] * d2)
    return np.hypot(gap[:, 0], gap[:, 1])


def link_surface_distance(scenario: Scenario, q: FloatArray) -> FloatArray:
    """Least distance between the two arms' link surfaces for joint rows ``q`` (n, 4)."""
    points = [
        _forward(np.asarray(arm.base, dtype=float), arm.heading, arm.links, q[:, 2 * i : 2 * i + 2])
        for i, arm in enumerate(scenario.arms)
    ]
    gaps = [
        _closest_distance(points[0][i], points[0][i + 1], points[1][j], points[1][j + 1])
        for i in range(2)
        for j in range(2)
    ]
    return np.min(gaps, axis=0) - scenario.arms[0].radius - scenario.arms[1].radius


def verify_trajectory(scenario: Scenario, trajectory: Trajectory) -> Verification:
    """Check a sampled schedule against every requirement of the problem.

    Checks: uniform time grid ending at the duration; monotone progress from
    s = 0 to s = 1; the tip on the designated path; clearance; rest at both
    ends and at sharp corners; joint velocity and acceleration limits by
    finite differences of the positions; exported velocities consistent with
    the positions.
    """
    failures: list[str] = []
    t, s, q, qd = trajectory.t, trajectory.s, trajectory.q, trajectory.qd
    dt = float(t[1] - t[0])
    if np.max(np.abs(np.diff(t) - dt)) > 1e-9:
        failures.append("the samples are not uniform in time")
    if np.any(np.diff(s, axis=0) < -1e-12):
        arm = int(np.argmin(np.diff(s, axis=0).min(axis=0))) + 1
        failures.append(f"robot{arm} moves backward along its path")
    if not (np.all(s[0] == 0.0) and np.all(s[-1] == 1.0)):
        failures.append("the schedule does not run from s = 0 to s = 1")
    clearance = link_surface_distance(scenario, q)
    if clearance.min() < scenario.clearance - 1e-9:
        k = int(np.argmin(clearance))
        failures.append(
            f"the arms come {clearance[k]:.4g} apart at t = {t[k]:.4f} s, "
            f"less than the clearance {scenario.clearance:.4g}"
        )
    path_error = _path_error(scenario, s, q)
    if path_error > PATH_TOLERANCE * max(r.path.length for r in scenario.robots):
        failures.append(f"a tip leaves its designated path by {path_error:.3g}")
    velocity = np.gradient(q, dt, axis=0, edge_order=2)
    accel = np.diff(q, 2, axis=0) / dt**2
    vlim = np.concatenate([a.velocity_limit for a in scenario.arms])
    alim = np.concatenate([a.acceleration_limit for a in scenario.arms])
    v_ratio = float(np.max(np.abs(velocity) / vlim))
    a_ratio = float(np.max(np.abs(accel) / alim))
    if v_ratio > 1.0 + LIMIT_TOLERANCE:
        failures.append(f"a joint velocity reaches {v_ratio:.4f} of its limit")
    if a_ratio > 1.0 + LIMIT_TOLERANCE:
        failures.append(f"a joint acceleration reaches {a_ratio:.4f} of its limit")
    if np.max(np.abs(velocity - qd) / vlim) > CONSISTENCY_TOLERANCE:
        failures.append("the exported joint velocities do not match the positions")
    if np.any(qd[0] != 0.0) or np.any(qd[-1] != 0.0):
        failures.append("the arms are not at rest at the start and the end")
    failures.extend(_corner_failures(scenario, s, qd, alim, dt))
    return Verification(not failures, tuple(failures), float(clearance.min()), v_ratio, a_ratio, path_error)


def _path_error(scenario: Scenario, s: FloatArray, q: FloatArray) -> float:
    errors = []
    for i, robot in enumerate(scenario.robots):
        arm = robot.arm
        tip = _forward(np.asarray(arm.base, dtype=float), arm.heading, arm.links, q[:, 2 * i : 2 * i + 2])[2]
        errors.append(np.hypot(*(tip - robot.path.points(s[:, i])).T).max())
    return float(max(errors))


def _corner_failures(scenario: Scenario, s: FloatArray, qd: FloatArray, alim: FloatArray, dt: float) -> list[str]:
    """An arm passing a sharp corner must be at rest there: its speed near the corner is at most accel * dt."""
    failures = []
    for i, robot in enumerate(scenario.robots):
        for corner in robot.corners:
            k = int(np.argmin(np.abs(s[:, i] - corner)))
            speed = np.abs(qd[k, 2 * i : 2 * i + 2])
            if np.any(speed > 2.0 * alim[2 * i : 2 * i + 2] * dt):
                failures.append(f"robot{i + 1} does not rest at its sharp corner s = {corner:.4f}")
    return failures
