"""A GIF of the two arms moving along a schedule, beside the chart with a cursor on the curve."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import IO

import numpy as np

from ..io.files import Writer, commit_all
from .result import Result

#: Frames per second of the GIF.
FPS = 20


def animation_writer(result: Result, frames: int | None = None) -> Writer:
    """A GIF :data:`~coordchart.schedule.io.files.Writer`: left the arms and their paths, right the chart and a cursor.

    Parameters
    ----------
    result : Result
    frames : int, optional
        Number of frames, evenly spaced in time over the schedule; by default
        :data:`FPS` per second of the schedule, so the GIF plays in real time.
    """
    count = frames if frames is not None else frame_count(result)

    def write(handle: IO[bytes]) -> None:
        with tempfile.TemporaryDirectory() as folder:
            # Pillow's GIF writer wants a file name; the bytes then go through the caller's atomic commit.
            target = Path(folder) / "animation.gif"
            _render(result, target, count)
            handle.write(target.read_bytes())

    return write


def frame_count(result: Result) -> int:
    """Frames of a real-time GIF of the schedule: :data:`FPS` per second, both ends included."""
    return max(round(result.duration * FPS) + 1, 2)


def animate(result: Result, path: str | Path, frames: int | None = None) -> Path:
    """Write ``path`` (GIF) atomically; see :func:`animation_writer`."""
    return commit_all([(Path(path), animation_writer(result, frames))])[0]


def _render(result: Result, path: Path, frames: int) -> None:
    """Draw the chart and the paths once, then only move the arms and the cursor from frame to frame."""
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.6), layout="constrained")
    axes = fig.subplots(1, 2)
    _draw_still(result, axes)
    moving = _draw_moving(result, axes, 0.0)  # the title too, so that the layout below makes room for it
    # Lay the figure out once: the frames differ only in the arms and the cursor, and a layout per frame
    # costs as much as drawing it.
    fig.draw_without_rendering()
    fig.set_layout_engine("none")
    shares = np.linspace(0.0, 1.0, frames)

    def update(k: int) -> None:
        for artist in moving:
            artist.remove()
        moving[:] = _draw_moving(result, axes, float(shares[k]))

    FuncAnimation(fig, update, frames=frames, blit=False).save(
        path, writer=PillowWriter(fps=FPS), progress_callback=_progress
    )


def _progress(frame: int, frames: int) -> None:
    """A frame counter on an interactive terminal; a log or a pipe gets nothing (stderr stays one sentence)."""
    if sys.stderr.isatty():
        end = "\n" if frame + 1 == frames else ""
        print(f"\ranimation.gif: frame {frame + 1} of {frames}", end=end, file=sys.stderr, flush=True)


def draw_frame(result: Result, axes, share: float) -> None:
    """One frame on two Axes: left the arms at ``share`` (0 to 1) of the schedule, right the chart with a cursor."""
    for ax in axes:
        ax.clear()
    _draw_still(result, axes)
    _draw_moving(result, axes, share)


def _draw_still(result: Result, axes) -> None:
    """What every frame shares: the paths and their key, the chart with the schedule's curve."""
    from ...chart.plot import draw_chart, draw_paths

    ax_arms, ax_chart = axes
    limits = _workspace_limits(result)
    draw_paths(result.scenario, ax_arms)
    ax_arms.set_xlim(*limits[0])
    ax_arms.set_ylim(*limits[1])
    # Both keys below their panels: inside, they would hide a path's end or part of the chart.
    key = _key(bool(result.scenario.obstacles))
    ax_arms.legend(handles=key, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncols=4, frameon=False)
    draw_chart(result.chart, ax_chart)
    s = result.trajectory.s
    ax_chart.plot(s[:, 0], s[:, 1], color="tab:red", lw=2, label="schedule")
    ax_chart.plot([], [], "o", color="tab:red", ms=9, label="now")
    ax_chart.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncols=4, frameon=False)


def _draw_moving(result: Result, axes, share: float) -> list:
    """The arms at ``share`` of the schedule and the cursor on the chart; the artists added."""
    from ...chart.plot import LABEL_WIDTH, draw_arms, wrapped

    ax_arms, ax_chart = axes
    trajectory = result.trajectory
    k = round(share * (len(trajectory.t) - 1))
    s1, s2 = trajectory.s[k]
    before = len(ax_arms.lines), len(ax_arms.patches)
    draw_arms(result.scenario, s1, s2, ax_arms)
    # The method names the schedule once, in the figure's title, which starts at the figure's left edge (centred
    # over the arms it ran past it); the chart's key just says "schedule".
    title = f"t = {trajectory.t[k]:.3f} s of {result.duration:.3f} s: {result.method}"
    ax_arms.figure.suptitle(wrapped(title, 3 * LABEL_WIDTH), x=0.01, ha="left", fontsize=9)
    # Above the start and goal markers and past the frame as they are, so that it shows at both ends too.
    cursor = ax_chart.plot([s1], [s2], "o", color="tab:red", mec="white", mew=1.0, ms=9, zorder=7, clip_on=False)
    return [*ax_arms.lines[before[0] :], *ax_arms.patches[before[1] :], *cursor]


def _key(obstacles: bool) -> list:
    """Legend entries of the workspace panel: which colour is which robot, the markers, and static obstacles."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from ...chart.plot import ROBOT_COLOURS

    robots = [Line2D([], [], color=c, lw=3, label=f"robot {i + 1}") for i, c in enumerate(ROBOT_COLOURS)]
    return [
        *robots,
        Line2D([], [], color="0.3", ls="--", label="designated path"),
        Line2D([], [], color="0.3", marker="o", ls="", label="path start"),
        Line2D([], [], color="0.3", marker="s", ls="", label="path end"),
        Line2D([], [], color="k", marker="^", ls="", label="base"),
        *([Patch(color="k", alpha=0.6, label="static obstacle")] if obstacles else []),
    ]


def _workspace_limits(result: Result) -> tuple[tuple[float, float], tuple[float, float]]:
    points = [np.asarray(arm.base) for arm in result.scenario.arms]
    for robot in result.scenario.robots:
        points.extend(robot.path.points(np.linspace(0, 1, 50)))
    for obstacle in result.scenario.obstacles:
        points.extend(obstacle.cores.reshape(-1, 2))
    pts = np.asarray(points)
    reach = max(sum(arm.links) for arm in result.scenario.arms) * 0.25
    return (pts[:, 0].min() - reach, pts[:, 0].max() + reach), (pts[:, 1].min() - reach, pts[:, 1].max() + reach)
