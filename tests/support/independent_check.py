"""Audit a `coordchart solve` output folder against its scenario, sharing no code with coordchart.

Usage: ``python tests/support/independent_check.py SCENARIO.toml OUT_DIR [CSV]``; prints the
figures and exits 1 on any violation. Only the standard library and numpy:
its own path geometry, kinematics, distances and finite differences. ``CSV`` is
``trajectory.csv`` (default) or ``trajectory_smooth.csv``. Jerk is checked by
third differences wherever a jerk limit applies: the scenario's ``jerk_limit``,
or for the smoothed file the limit its ``summary.json`` reports.
"""

from __future__ import annotations

import itertools
import json
import sys
import tomllib
from pathlib import Path

import numpy as np

# No allowance over any limit: divided differences of a motion within its limits stay within them
# (mean-value theorem). Only the floating-point error of a position, in the file and in the inverse
# kinematics that made it, is allowed for.
POSITION_ROUNDING = 1e-12  # rad


def polyline_pieces(points: np.ndarray, blend: float) -> list[tuple]:
    """('L', a, b) and ('A', centre, radius, start_angle, sweep) pieces of a blended polyline."""
    pieces, start = [], points[0]
    for k in range(1, len(points) - 1):
        d_in = (points[k] - points[k - 1]) / np.linalg.norm(points[k] - points[k - 1])
        d_out = (points[k + 1] - points[k]) / np.linalg.norm(points[k + 1] - points[k])
        cross = d_in[0] * d_out[1] - d_in[1] * d_out[0]
        turn = np.arctan2(cross, d_in @ d_out)
        if blend == 0.0 or abs(turn) < 1e-9:
            pieces.append(("L", start, points[k]))
            start = points[k]
            continue
        tangent = blend * np.tan(abs(turn) / 2)
        a, b = points[k] - tangent * d_in, points[k] + tangent * d_out
        pieces.append(("L", start, a))
        normal = np.sign(turn) * np.array([-d_in[1], d_in[0]])
        centre = a + blend * normal
        pieces.append(("A", centre, blend, np.arctan2(*(a - centre)[::-1]), turn))
        start = b
    pieces.append(("L", start, points[-1]))
    return pieces


def arc_piece(a, via, c) -> tuple:
    m = np.array([[2 * (via - a)[0], 2 * (via - a)[1]], [2 * (c - a)[0], 2 * (c - a)[1]]])
    centre = np.linalg.solve(m, [via @ via - a @ a, c @ c - a @ a])
    radius = np.linalg.norm(a - centre)
    angle = lambda p: np.arctan2(*(p - centre)[::-1])  # noqa: E731
    ccw = ((via - a)[0] * (c - a)[1] - (via - a)[1] * (c - a)[0]) > 0
    sweep = (angle(c) - angle(a)) % (2 * np.pi)
    return ("A", centre, radius, angle(a), sweep if ccw else sweep - 2 * np.pi)


def path_points(spec: dict, s: np.ndarray) -> tuple[np.ndarray, list[float]]:
    """Points at normalized arc length ``s`` and the s of sharp corners."""
    kind = spec["type"]
    if kind == "line":
        pieces = [("L", np.array(spec["start"], float), np.array(spec["end"], float))]
    elif kind == "arc":
        pieces = [arc_piece(*(np.array(spec[k], float) for k in ("start", "via", "end")))]
    else:
        pieces = polyline_pieces(np.array(spec["points"], float), float(spec.get("blend", 0.0)))
    lengths = np.array([np.linalg.norm(p[2] - p[1]) if p[0] == "L" else p[2] * abs(p[4]) for p in pieces])
    ends = np.cumsum(lengths)
    arc = s * ends[-1]
    out = np.zeros((len(s), 2))
    for k, piece in enumerate(pieces):
        mask = (arc >= ends[k] - lengths[k]) & (arc <= ends[k] + 1e-12)
        u = (arc[mask] - (ends[k] - lengths[k])) / max(lengths[k], 1e-300)
        if piece[0] == "L":
            out[mask] = piece[1] + u[:, None] * (piece[2] - piece[1])
        else:
            angle = piece[3] + u * piece[4]
            out[mask] = piece[1] + piece[2] * np.column_stack([np.cos(angle), np.sin(angle)])
    corners = []
    if kind == "polyline" and float(spec.get("blend", 0.0)) == 0.0:
        corners = [e / ends[-1] for e in ends[:-1] if lengths.size > 1]
    return out, corners


def arm_points(robot: dict, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    base = np.array(robot["base"], float)
    l1, l2 = robot["links"]
    a1 = robot.get("heading", 0.0) + q[:, 0]
    elbow = base + l1 * np.column_stack([np.sin(a1), np.cos(a1)])
    tip = elbow + l2 * np.column_stack([np.sin(a1 + q[:, 1]), np.cos(a1 + q[:, 1])])
    return np.broadcast_to(base, elbow.shape), elbow, tip


def point_to_segment(p, a, b) -> np.ndarray:
    ab = b - a
    u = np.clip(np.einsum("nj,nj->n", p - a, ab) / np.einsum("nj,nj->n", ab, ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + u[:, None] * ab), axis=1)


def segment_distance(a, b, c, d) -> np.ndarray:
    """Least distance between planar segments: 0 if they cross, else the least end-point distance."""

    def orient(p, q, r):
        return np.sign((q - p)[:, 0] * (r - p)[:, 1] - (q - p)[:, 1] * (r - p)[:, 0])

    crossing = (orient(a, b, c) * orient(a, b, d) < 0) & (orient(c, d, a) * orient(c, d, b) < 0)
    ends = np.min(
        [point_to_segment(a, c, d), point_to_segment(b, c, d), point_to_segment(c, a, b), point_to_segment(d, a, b)],
        axis=0,
    )
    return np.where(crossing, 0.0, ends)


def jerk_limit(robot: dict, name: str, summary: dict, smooth: bool) -> np.ndarray | None:
    """The jerk limit that applies to a robot's exported motion, or None."""
    if "jerk_limit" in robot:
        return np.array(robot["jerk_limit"], float)
    return np.array(summary["jerk"]["limit"][name], float) if smooth else None


def audit(scenario_file: Path, folder: Path, csv: str = "trajectory.csv") -> list[str]:
    spec = tomllib.loads(scenario_file.read_text())
    robots = [spec[f"robot{k}"] for k in range(1, 1 + sum(1 for key in spec if key.startswith("robot")))]
    clearance = spec.get("schedule", {}).get("clearance", 0.0)
    header = (folder / csv).read_text().splitlines()[0].split(",")
    table = np.loadtxt(folder / csv, delimiter=",", skiprows=1)
    summary = json.loads((folder / "summary.json").read_text())
    smooth = csv == "trajectory_smooth.csv"
    col = {name: table[:, k] for k, name in enumerate(header)}
    t = col["t"]
    dt = t[1] - t[0]
    problems = []
    duration = summary["jerk"]["duration"] if smooth else summary["duration"]
    if abs(t[-1] - duration) > 1e-9:
        problems.append(f"summary duration {duration} is not the trajectory's {t[-1]}")
    if np.abs(np.diff(t) - dt).max() > 1e-9:
        problems.append("time steps are not uniform")
    gaps = []
    for i, robot in enumerate(robots):
        name = f"robot{i + 1}"
        q = np.column_stack([col[f"{name}_q1"], col[f"{name}_q2"]])
        s = col[f"s{i + 1}"]
        if np.diff(s).min() < -1e-12 or s[0] != 0 or s[-1] != 1:
            problems.append(f"{name} does not progress monotonically from 0 to 1")
        points, corners = path_points(robot["path"], s)
        tip = arm_points(robot, q)[2]
        if np.linalg.norm(tip - points, axis=1).max() > 1e-6:
            problems.append(f"{name} leaves its path by {np.linalg.norm(tip - points, axis=1).max():.3g}")
        velocity = np.diff(q, axis=0) / dt
        accel = np.diff(q, 2, axis=0) / dt**2
        vlim, alim = np.array(robot["velocity_limit"]), np.array(robot["acceleration_limit"])
        vratio = ((np.abs(velocity) - 2 * POSITION_ROUNDING / dt) / vlim).max()
        aratio = ((np.abs(accel) - 4 * POSITION_ROUNDING / dt**2) / alim).max(initial=0.0)  # none for one step
        exported = [
            (np.abs(np.column_stack([col[f"{name}_{kind}1"], col[f"{name}_{kind}2"]])) / limit).max()
            for kind, limit in (("qd", vlim), ("qdd", alim))
        ]
        print(
            f"{name}: finite differences reach velocity {vratio:.6f} and acceleration {aratio:.6f} of the limits; "
            f"exported columns {exported[0]:.6f} and {exported[1]:.6f}"
        )
        if max(vratio, aratio, *exported) > 1.0:
            problems.append(
                f"{name} exceeds a joint limit (velocity {vratio:.6f}, acceleration {aratio:.6f}, "
                f"exported {exported[0]:.6f}, {exported[1]:.6f})"
            )
        if (
            np.abs(velocity[0]).max() > np.max(robot["acceleration_limit"]) * dt
            or np.abs(velocity[-1]).max() > np.max(robot["acceleration_limit"]) * dt
        ):
            problems.append(f"{name} is not at rest at the ends")
        for corner in corners:
            k = int(np.argmin(np.abs(s - corner)))
            if np.abs(velocity[max(k - 1, 0)]).max() > 2 * np.max(robot["acceleration_limit"]) * dt:
                problems.append(f"{name} does not stop at its sharp corner s = {corner:.4f}")
        limit = jerk_limit(robot, name, summary, smooth)
        if limit is not None:
            # A third divided difference is a mean of the jerk (Peano kernel): within the limit with no allowance
            # but the positions' rounding, 1 + 3 + 3 + 1 of it.
            jerk = np.abs(np.diff(q, 3, axis=0)) / dt**3
            jratio = ((jerk - 8 * POSITION_ROUNDING / dt**3) / limit).max()
            print(f"{name}: third differences reach {jratio:.6f} of the jerk limit")
            if jratio > 1.0:
                problems.append(f"{name} exceeds its jerk limit ({jratio:.6f})")
        gaps.append(arm_points(robot, q))
    for i, j in itertools.combinations(range(len(robots)), 2):
        distance = np.min(
            [
                segment_distance(gaps[i][a], gaps[i][a + 1], gaps[j][b], gaps[j][b + 1])
                for a in range(2)
                for b in range(2)
            ],
            axis=0,
        )
        surface = distance - robots[i].get("radius", 0.0) - robots[j].get("radius", 0.0)
        pair = "the arms" if len(robots) == 2 else f"robot{i + 1} and robot{j + 1}"
        print(f"duration {t[-1]:.4f} s, {pair}: least link-surface gap {surface.min():.4f} (clearance {clearance})")
        if surface.min() < clearance - 1e-6:
            problems.append(f"{pair} come {surface.min():.4g} apart, less than the clearance {clearance}")
    return problems


if __name__ == "__main__":
    found = audit(Path(sys.argv[1]), Path(sys.argv[2]), *sys.argv[3:4])
    for problem in found:
        print("VIOLATION:", problem)
    sys.exit(1 if found else 0)
