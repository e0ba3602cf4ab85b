"""Drawing with matplotlib: arms, paths, virtual obstacles and the chart.

Every function takes an optional ``Axes`` and returns the ``Axes`` it drew
on; matplotlib is imported only when a function runs without one.
"""

from __future__ import annotations

import itertools
import textwrap
from typing import TYPE_CHECKING, Any

import numpy as np

from .coordination import CoordinationChart
from .scenario import Scenario
from .types import FloatArray
from .virtual import Obstacle, VirtualObstacle, point_virtual_obstacle

if TYPE_CHECKING:
    from matplotlib.axes import Axes

ROBOT_COLOURS = ("tab:blue", "tab:orange")


#: Characters per line of a legend entry or title naming a schedule (method names nest and grow long).
LABEL_WIDTH = 48


def wrapped(text: str, width: int = LABEL_WIDTH) -> str:
    """``text`` broken into lines of at most ``width`` characters, so a long method name keeps a figure narrow."""
    return textwrap.fill(text, width=width, break_long_words=False)


def _axes(ax: Axes | None, equal: bool = True) -> Axes:
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots(figsize=(6, 5))
    if equal:
        ax.set_aspect("equal")
    return ax


def draw_paths(scenario: Scenario, ax: Axes | None = None) -> Axes:
    """Both designated paths, start (circle) and goal (square) marked, and the static obstacles (black)."""
    ax = _axes(ax)
    for obstacle in scenario.obstacles:
        draw_obstacle(obstacle, ax)
    s = np.linspace(0.0, 1.0, 400)
    for k, (robot, colour) in enumerate(zip(scenario.robots, ROBOT_COLOURS, strict=True)):
        pts = robot.path.points(s)
        ax.plot(pts[:, 0], pts[:, 1], color=colour, lw=1.5, ls="--", label=f"robot {k + 1} path")
        ax.plot(*pts[0], "o", color=colour)
        ax.plot(*pts[-1], "s", color=colour)
        ax.plot(*robot.arm.base, "k^", ms=8)
    return label_workspace(ax)


def draw_arms(scenario: Scenario, s1: float, s2: float, ax: Axes | None = None, alpha: float = 1.0) -> Axes:
    """Both arms at ``(s1, s2)``, links drawn as capsules of their radius."""
    ax = _axes(ax)
    for robot, s, colour in zip(scenario.robots, (s1, s2), ROBOT_COLOURS, strict=True):
        draw_arm(robot.arm, robot.positions([s])[0], ax, colour=colour, alpha=alpha)
    return ax


def draw_arm(arm: Any, q: FloatArray, ax: Axes | None = None, colour: str = "tab:blue", alpha: float = 1.0) -> Axes:
    """One arm at joint angles ``q`` (shape (2,), rad): its links' centre lines, and their capsules of its radius."""
    ax = _axes(ax)
    elbow, tip = arm.forward(np.asarray(q, dtype=float))
    joints = np.array([arm.base, elbow, tip], dtype=float)
    if arm.radius > 0:
        # Outlines in data units: the capsules keep their true width whatever the figure's layout does later.
        for start, end in itertools.pairwise(joints):
            ax.fill(*_capsule(start, end, arm.radius).T, color=colour, alpha=0.35 * alpha, lw=0)
    ax.plot(joints[:, 0], joints[:, 1], "o-", color=colour, lw=1.5, ms=3, alpha=alpha)
    return ax


def draw_point_virtual_obstacle(arm: Any, p: FloatArray, ax: Axes | None = None, colour: str = "tab:red") -> Axes:
    """The explicit ``V(p)`` of a point obstacle (seed Figs. 3b-5b) and the arm's workspace."""
    ax = _axes(ax)
    _draw_workspace(arm, ax)
    vo = point_virtual_obstacle(arm, p)
    for curve in vo.curves:
        ax.plot(curve[:, 0], curve[:, 1], color=colour, lw=2)
    ax.plot(*p, "kx", ms=8)
    ax.set_title(f"V(p), case {vo.case}")
    return label_workspace(ax)


def draw_virtual_obstacle(
    vo: VirtualObstacle, ax: Axes | None = None, colour: str = "tab:red", samples: int = 220
) -> Axes:
    """``V(A)`` filled (Theorem 1: where the arm's gap is negative) and the obstacle ``A``.

    The fill is the zero level set of the continuous gap on a ``samples`` grid, so its edge is interpolated
    between grid points: smooth, not a staircase of cells.
    """
    ax = _axes(ax)
    arm = vo.arm
    inner, outer = arm.reach
    lin = np.linspace(-outer, outer, samples)
    x, y = np.meshgrid(lin + arm.base[0], lin + arm.base[1])
    radius = np.hypot(x - arm.base[0], y - arm.base[1])
    # Negative exactly inside V(A) and within reach; continuous, so its contour is a smooth outline.
    field = np.maximum(vo.gap(np.stack([x, y], axis=-1)), np.maximum(radius - outer, inner - radius))
    ax.contourf(x, y, field, levels=[float(field.min()) - 1.0, 0.0], colors=[colour], alpha=0.35, antialiased=True)
    _draw_workspace(arm, ax)
    draw_obstacle(vo.obstacle, ax)
    return label_workspace(ax)


def label_workspace(ax: Axes, unit: str = "scenario length unit") -> Axes:
    """Name a workspace panel's axes: x and y in ``unit``; the drawing functions call it with the default."""
    ax.set_xlabel(f"x ({unit})")
    ax.set_ylabel(f"y ({unit})")
    return ax


def draw_obstacle(obstacle: Obstacle, ax: Axes | None = None, colour: str = "k") -> Axes:
    """A static obstacle: a filled polygon, or each core segment as its grown capsule (a line or cross if not grown)."""
    ax = _axes(ax)
    if obstacle.filled:
        ax.fill(*obstacle.cores[:, 0, :].T, color=colour, alpha=0.6)
        return ax
    for start, end in obstacle.cores.reshape(-1, 2, 2):
        if obstacle.grow > 0.0:
            ax.fill(*_capsule(start, end, obstacle.grow).T, color=colour, alpha=0.6)
        elif np.allclose(start, end):
            ax.plot(*start, "x", color=colour, ms=8)
        else:
            ax.plot(*np.stack([start, end]).T, color=colour, lw=2)
    return ax


def _capsule(start: FloatArray, end: FloatArray, radius: float, samples: int = 40) -> FloatArray:
    """Outline of the points within ``radius`` of segment ``[start, end]``, shape (2 * samples, 2)."""
    delta = end - start
    heading = np.arctan2(delta[1], delta[0]) if np.any(delta) else 0.0
    arc = np.linspace(-np.pi / 2, np.pi / 2, samples)
    cap_end = end + radius * np.column_stack([np.cos(heading + arc), np.sin(heading + arc)])
    cap_start = start + radius * np.column_stack([np.cos(heading + np.pi + arc), np.sin(heading + np.pi + arc)])
    return np.vstack([cap_end, cap_start])


def _draw_workspace(arm: Any, ax: Axes) -> None:
    angle = np.linspace(0.0, 2.0 * np.pi, 300)
    for r in arm.reach:
        ax.plot(arm.base[0] + r * np.cos(angle), arm.base[1] + r * np.sin(angle), color="0.6", lw=0.8)


def draw_chart(
    chart: CoordinationChart, ax: Axes | None = None, colour: str = "0.35", robots: tuple[int, int] = (1, 2)
) -> Axes:
    """The coordination chart (seed Fig. 9): ``s1`` across, ``s2`` up, collisions shaded.

    ``robots``: the numbers of the robots on the s1 and s2 axes (a pair of a cell).
    """
    ax = _axes(ax)
    from matplotlib.collections import PolyCollection
    from matplotlib.patches import Patch

    # A few polygons traced through the certified interval ends: edges straight between columns, no seams.
    regions = PolyCollection(chart.regions(), facecolors=colour, edgecolors=colour, linewidths=0.6)
    ax.add_collection(regions)
    ax.plot([0, 1], [0, 1], ":", color="0.6", lw=0.8)
    # Markers drawn past the frame so they are not cut in half at the corners.
    ax.plot(0, 0, "o", color="tab:green", ms=8, clip_on=False, zorder=5, label="start (0, 0)")
    ax.plot(1, 1, "s", color="tab:red", ms=8, clip_on=False, zorder=5, label="goal (1, 1)")
    ax.add_artist(
        ax.legend(handles=[Patch(color=colour, label="collision")], loc="upper left", fontsize=8, framealpha=0.9)
    )
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    first, second = robots
    ax.set_xlabel(f"s{first} (robot {first}, normalized travelled distance)")
    ax.set_ylabel(f"s{second} (robot {second})")
    ax.set_title(f"coordination chart: {chart.name}")
    return ax


def draw_curve(s1: FloatArray, s2: FloatArray, ax: Axes | None = None, label: str | None = None, **style: Any) -> Axes:
    """A coordination curve ``(s1, s2)`` on a chart's axes."""
    ax = _axes(ax)
    ax.plot(s1, s2, label=label, **style)
    return ax
