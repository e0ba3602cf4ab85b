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


def animation_writer(result: Result, frames: int = 48) -> Writer:
    """A :data:`~schedule.export.Writer` of a GIF: left the arms and their paths, right the chart and a cursor.

    Parameters
    ----------
    result : Result
    frames : int
        Number of frames, evenly spaced in time over the schedule.
    """

    def write(handle: IO[bytes]) -> None:
        with tempfile.TemporaryDirectory() as folder:
            # Pillow's GIF writer wants a file name; the bytes then go through the caller's atomic commit.
            target = Path(folder) / "animation.gif"
            _render(result, target, frames)
            handle.write(target.read_bytes())

    return write


def animate(result: Result, path: str | Path, frames: int = 48) -> Path:
    """Write ``path`` (GIF) atomically; see :func:`animation_writer`."""
    return commit_all([(Path(path), animation_writer(result, frames))])[0]


def _render(result: Result, path: Path, frames: int) -> None:
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.figure import Figure

    from chart.plot import draw_arms, draw_chart, draw_paths

    trajectory = result.trajectory
    picks = np.linspace(0, len(trajectory.t) - 1, frames).round().astype(int)
    fig = Figure(figsize=(10, 4.6))
    ax_arms, ax_chart = fig.subplots(1, 2)
    draw_chart(result.chart, ax_chart)
    ax_chart.plot(trajectory.s[:, 0], trajectory.s[:, 1], color="tab:red", lw=2)
    (cursor,) = ax_chart.plot([], [], "o", color="tab:red", ms=9)
    limits = _workspace_limits(result)

    def frame(k: int):
        ax_arms.clear()
        draw_paths(result.scenario, ax_arms)
        s1, s2 = trajectory.s[picks[k]]
        draw_arms(result.scenario, s1, s2, ax_arms)
        ax_arms.set_xlim(*limits[0])
        ax_arms.set_ylim(*limits[1])
        now = trajectory.t[picks[k]]
        ax_arms.set_title(f"t = {now:.3f} s of {result.duration:.3f} s ({result.method})", fontsize=9)
        cursor.set_data([s1], [s2])
        return (cursor,)

    FuncAnimation(fig, frame, frames=frames, blit=False).save(path, writer=PillowWriter(fps=FPS))


def _workspace_limits(result: Result) -> tuple[tuple[float, float], tuple[float, float]]:
    points = [np.asarray(arm.base) for arm in result.scenario.arms]
    for robot in result.scenario.robots:
        points.extend(robot.path.points(np.linspace(0, 1, 50)))
    pts = np.asarray(points)
    reach = max(sum(arm.links) for arm in result.scenario.arms) * 0.25
    return (pts[:, 0].min() - reach, pts[:, 0].max() + reach), (pts[:, 1].min() - reach, pts[:, 1].max() + reach)
