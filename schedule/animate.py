"""A GIF of the two arms moving along a schedule, beside the chart with a cursor on the curve."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import IO

import numpy as np

from schedule.export import Writer, commit_all
from schedule.result import Result

#: Frames per second of the GIF.
FPS = 20


def animation_writer(result: Result, frames: int | None = None) -> Writer:
    """A :data:`~schedule.export.Writer` of a GIF: left the arms and their paths, right the chart and a cursor.

    Parameters
    ----------
    result : Result
    frames : int, optional
        Number of frames, evenly spaced in time over the schedule; by default
        :data:`FPS` per second of the schedule, so the GIF plays in real time.
    """
    count = frames if frames is not None else max(round(result.duration * FPS) + 1, 2)

    def write(handle: IO[bytes]) -> None:
        with tempfile.TemporaryDirectory() as folder:
            # Pillow's GIF writer wants a file name; the bytes then go through the caller's atomic commit.
            target = Path(folder) / "animation.gif"
            _render(result, target, count)
            handle.write(target.read_bytes())

    return write


def animate(result: Result, path: str | Path, frames: int | None = None) -> Path:
    """Write ``path`` (GIF) atomically; see :func:`animation_writer`."""
    return commit_all([(Path(path), animation_writer(result, frames))])[0]


def _render(result: Result, path: Path, frames: int) -> None:
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.6))
    axes = fig.subplots(1, 2)
    fig.tight_layout()
    shares = np.linspace(0.0, 1.0, frames)
    FuncAnimation(fig, lambda k: draw_frame(result, axes, float(shares[k])), frames=frames, blit=False).save(
        path, writer=PillowWriter(fps=FPS)
    )


def draw_frame(result: Result, axes, share: float) -> None:
    """One frame on two Axes: left the arms at ``share`` (0 to 1) of the schedule, right the chart with a cursor."""
    from chart.plot import draw_arms, draw_chart, draw_paths

    ax_arms, ax_chart = axes
    trajectory = result.trajectory
    k = round(share * (len(trajectory.t) - 1))
    s1, s2 = trajectory.s[k]
    limits = _workspace_limits(result)
    ax_arms.clear()
    draw_paths(result.scenario, ax_arms)
    draw_arms(result.scenario, s1, s2, ax_arms)
    ax_arms.set_xlim(*limits[0])
    ax_arms.set_ylim(*limits[1])
    ax_arms.set_title(f"t = {trajectory.t[k]:.3f} s of {result.duration:.3f} s ({result.method})", fontsize=9)
    ax_arms.legend(handles=_key(), fontsize=7, loc="upper right")
    ax_chart.clear()
    draw_chart(result.chart, ax_chart)
    ax_chart.plot(trajectory.s[:, 0], trajectory.s[:, 1], color="tab:red", lw=2)
    ax_chart.plot([s1], [s2], "o", color="tab:red", ms=9)


def _key() -> list:
    """Legend entries of the workspace panel: which colour is which robot, and the markers."""
    from matplotlib.lines import Line2D

    from chart.plot import ROBOT_COLOURS

    robots = [Line2D([], [], color=c, lw=3, label=f"robot {i + 1}") for i, c in enumerate(ROBOT_COLOURS)]
    return [
        *robots,
        Line2D([], [], color="0.3", ls="--", label="designated path"),
        Line2D([], [], color="0.3", marker="o", ls="", label="path start"),
        Line2D([], [], color="0.3", marker="s", ls="", label="path end"),
        Line2D([], [], color="k", marker="^", ls="", label="base"),
    ]


def _workspace_limits(result: Result) -> tuple[tuple[float, float], tuple[float, float]]:
    points = [np.asarray(arm.base) for arm in result.scenario.arms]
    for robot in result.scenario.robots:
        points.extend(robot.path.points(np.linspace(0, 1, 50)))
    pts = np.asarray(points)
    reach = max(sum(arm.links) for arm in result.scenario.arms) * 0.25
    return (pts[:, 0].min() - reach, pts[:, 0].max() + reach), (pts[:, 1].min() - reach, pts[:, 1].max() + reach)
