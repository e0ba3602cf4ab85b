"""Independent verification of a schedule: the continuous motion first, then its samples.

Nothing here reuses the planner's geometry: forward kinematics is written
again from the scenario contract, and link distances use the closest-point
(clamped parameter) method rather than the chart's virtual obstacles.

- :func:`verify_motion` checks the planned motion itself, densely in time:
  the exact joint rates against the limits, and the clearance *certified*
  between samples (the gap between the arms changes no faster than their
  link points can move, so a sampled gap far enough above the clearance
  proves the gap on the whole step; other steps are halved until proven or
  refuted).
- :func:`verify_trajectory` checks the exported samples: the exported
  ``qd`` and ``qdd`` within the limits, finite differences of the positions
  within the limits (by the mean-value theorem, divided differences of a
  motion within its limits are within them; only the floating-point error of
  the positions is allowed for), and ``qd`` consistent with the central
  differences within ``A dt / 2`` (the exact bound for ``|qdd| <= A``).
"""

from __future__ import annotations

import numpy as np

from ...chart.scenario import Scenario
from ...chart.types import FloatArray
from ..model.motion import Motion, joint_limits, joint_motion
from ..model.trajectory import Trajectory
from ..model.verification import Verification

#: Largest allowed distance between the forward-kinematics tip and the designated path, relative to its length.
PATH_TOLERANCE = 1e-7
#: Floating-point error of a tip position from forward kinematics, relative to the arm's reach (a few ulps).
ROUNDING_PER_REACH = 1e-13
#: Floating-point error of a joint position, rad: finite differences of positions are allowed this much noise.
POSITION_ROUNDING = 1e-12
#: Time samples per second of the continuous check, and most samples of one check.
MOTION_CHECK_RATE = 4000.0
MOTION_CHECK_SAMPLES = 200_000
#: Halvings of a time step at most while certifying the clearance.
CERTIFY_ROUNDS = 24
#: Most extra samples one certification may take. A motion that grazes the clearance along a stretch
#: doubles its doubtful steps every round (2**24 times over); past this it is "cannot be proven clear".
#: The bundled scenarios' schedules need at most about 16,000.
CERTIFY_BUDGET = 500_000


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


def _gap_speed(scenario: Scenario) -> float:
    """Fastest the gap between the arms can change, length unit / s: no link point outruns its tip's bound."""
    return float(
        sum(
            (arm.links[0] + arm.links[1]) * arm.velocity_limit[0] + arm.links[1] * arm.velocity_limit[1]
            for arm in scenario.arms
        )
    )


def verify_motion(scenario: Scenario, motion: Motion) -> Verification:
    """Check a planned motion on its continuous time law.

    Checks, at :data:`MOTION_CHECK_RATE` samples per second: monotone progress
    from rest at s = 0 to rest at s = 1; the tip on the designated path;
    every joint's exact velocity and acceleration within its limit; rest at
    sharp corners; and the clearance, certified between the samples.
    """
    duration = motion.duration
    count = min(max(int(duration * MOTION_CHECK_RATE), 2), MOTION_CHECK_SAMPLES)
    times = np.linspace(0.0, duration, count + 1)
    s, sd, sdd = motion.progress(times)
    q, qd, qdd = joint_motion(scenario, s, sd, sdd)
    failures = _progress_failures(s, qd)
    vlim, alim = joint_limits(scenario)
    ratios = (float(np.max(np.abs(qd) / vlim)), float(np.max(np.abs(qdd) / alim)))
    for name, ratio in zip(("velocity", "acceleration"), ratios, strict=True):
        if ratio > 1.0:
            failures.append(f"a joint {name} of the planned motion reaches {ratio:.9f} of its limit")
    path_error = _path_error(scenario, s, q)
    if path_error > _path_tolerance(scenario):
        failures.append(f"a tip leaves its designated path by {path_error:.3g}")
    failures.extend(_corner_failures(scenario, s, qd, alim, times[1] - times[0]))
    clearance, certified = _certified_clearance(scenario, motion, times, link_surface_distance(scenario, q))
    if not certified:
        failures.append(
            f"the planned motion comes {clearance:.4g} apart (the clearance is {scenario.clearance:.4g}) "
            "or cannot be proven clear between its samples"
        )
    return Verification.of(failures, clearance, ratios, path_error)


def _certified_clearance(scenario: Scenario, motion: Motion, times: FloatArray, gaps: FloatArray) -> tuple[float, bool]:
    """Least sampled link gap, and whether the gap provably stays at or above the clearance throughout.

    Between samples ``h`` apart the gap is at least ``(g_k + g_{k+1} - V h) / 2``, ``V`` the
    fastest it can change; steps that this does not prove are halved, up to
    :data:`CERTIFY_ROUNDS` times and :data:`CERTIFY_BUDGET` samples, and any
    sample at or below the clearance refutes.
    """
    speed, clearance = _gap_speed(scenario), scenario.clearance
    least = float(gaps.min())
    budget = CERTIFY_BUDGET
    for _ in range(CERTIFY_ROUNDS):
        # A sample at the clearance itself refutes too: with a safe distance of zero, a gap of exactly 0 is
        # links that touch or cross, and no halving could ever prove such a stretch clear.
        if least <= clearance:
            return least, False
        step = np.diff(times)
        slack = gaps - clearance
        doubtful = (slack[:-1] + slack[1:] - speed * step) / 2.0 < 0.0
        if not doubtful.any():
            return least, True
        budget -= int(doubtful.sum())
        if budget < 0:
            return least, False
        middles = 0.5 * (times[:-1][doubtful] + times[1:][doubtful])
        s, sd, sdd = motion.progress(middles)
        middle_gaps = link_surface_distance(scenario, joint_motion(scenario, s, sd, sdd)[0])
        least = min(least, float(middle_gaps.min()))
        # Keep only the doubtful steps, each now split in two.
        times = np.column_stack([times[:-1][doubtful], middles, times[1:][doubtful]])
        gaps = np.column_stack([gaps[:-1][doubtful], middle_gaps, gaps[1:][doubtful]])
        times, gaps = _split_steps(times), _split_steps(gaps)
    return least, False


def _split_steps(triples: FloatArray) -> FloatArray:
    """Rows ``(a, m, b)`` of independent steps as a flat sequence of steps ``a-m, m-b`` separated by NaN gaps."""
    separated = np.column_stack([triples, np.full(len(triples), np.nan)])
    return separated.ravel()[:-1]


def _progress_failures(s: FloatArray, qd: FloatArray) -> list[str]:
    failures = []
    if np.any(np.diff(s, axis=0) < -1e-12):
        arm = int(np.argmin(np.diff(s, axis=0).min(axis=0))) + 1
        failures.append(f"robot{arm} moves backward along its path")
    if not (np.all(s[0] == 0.0) and np.all(s[-1] == 1.0)):
        failures.append("the schedule does not run from s = 0 to s = 1")
    if np.any(qd[0] != 0.0) or np.any(qd[-1] != 0.0):
        failures.append("the arms are not at rest at the start and the end")
    return failures


def verify_trajectory(scenario: Scenario, trajectory: Trajectory) -> Verification:
    """Check exported samples against every requirement of the problem.

    Checks: uniform time grid ending at the duration; monotone progress from
    rest at s = 0 to rest at s = 1; the tip on the designated path;
    clearance at the samples; rest at sharp corners; the exported ``qd`` and
    ``qdd`` and the finite differences of the positions within the limits;
    exported velocities consistent with the positions.
    """
    t, s, q, qd, qdd = trajectory.t, trajectory.s, trajectory.q, trajectory.qd, trajectory.qdd
    dt = float(t[1] - t[0])
    failures = _progress_failures(s, qd)
    if np.max(np.abs(np.diff(t) - dt)) > 1e-9:
        failures.append("the samples are not uniform in time")
    clearance = link_surface_distance(scenario, q)
    if clearance.min() < scenario.clearance:
        k = int(np.argmin(clearance))
        failures.append(
            f"the arms come {clearance[k]:.4g} apart at t = {t[k]:.4f} s, "
            f"less than the clearance {scenario.clearance:.4g}"
        )
    path_error = _path_error(scenario, s, q)
    if path_error > _path_tolerance(scenario):
        failures.append(f"a tip leaves its designated path by {path_error:.3g}")
    vlim, alim = joint_limits(scenario)
    difference_v = np.abs(np.diff(q, axis=0)) / dt
    difference_a = np.abs(np.diff(q, 2, axis=0)) / dt**2
    noise_v, noise_a = 2.0 * POSITION_ROUNDING / dt, 4.0 * POSITION_ROUNDING / dt**2
    ratios = (
        float(max(np.max(np.abs(qd) / vlim), np.max((difference_v - noise_v) / vlim))),
        # A motion of one step (two rows) has no second difference: initial=0 rather than a reduction error.
        float(max(np.max(np.abs(qdd) / alim), np.max((difference_a - noise_a) / alim, initial=0.0))),
    )
    for name, ratio in zip(("velocity", "acceleration"), ratios, strict=True):
        if ratio > 1.0:
            failures.append(f"an exported joint {name} reaches {ratio:.9f} of its limit")
    central = (q[2:] - q[:-2]) / (2.0 * dt)
    if np.any(np.abs(central - qd[1:-1]) > alim * dt / 2.0 + noise_v):
        failures.append("the exported joint velocities do not match the positions")
    failures.extend(_corner_failures(scenario, s, qd, alim, dt))
    return Verification.of(failures, float(clearance.min()), ratios, path_error)


def _path_tolerance(scenario: Scenario) -> float:
    """Largest allowed tip distance from the path: relative to the path, but never below the rounding of
    forward kinematics at the arms' reach (a path of 1e-12 is planned exactly; its tips are not that exact)."""
    rounding = ROUNDING_PER_REACH * max(sum(arm.links) for arm in scenario.arms)
    return max(PATH_TOLERANCE * max(r.path.length for r in scenario.robots), rounding)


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


def jerk_ratio(trajectory: Trajectory, limits: FloatArray) -> float:
    """Largest third divided difference of the exported positions over the jerk limit (shape (4,), rad/s^3).

    ``Delta^3 q / dt^3`` is the mean of ``q'''`` under the quadratic B-spline
    kernel over three steps (Peano), so for a motion whose jerk stays within
    its limit it does too, at any ``dt``: no allowance for the difference
    itself. Only the floating-point error of the positions is allowed for,
    ``(1 + 3 + 3 + 1) POSITION_ROUNDING / dt^3``.
    """
    dt = trajectory.dt
    third = np.abs(np.diff(trajectory.q, 3, axis=0)) / dt**3
    return float(np.max((third - 8.0 * POSITION_ROUNDING / dt**3) / limits))
