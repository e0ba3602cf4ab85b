"""A GIF of the two arms moving along a schedule, beside the chart with a cursor on the curve."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from schedule.result import Result

#: Frames per second of the GIF.
FPS = 20


def animate(result: Result, path: str | Path, frames: int = 48) -> Path:
    """Write ``path`` (GIF): left the arms and their paths, right the chart, the curve and a cursor.

    Parameters
    ----------
    result : Result
    path : str or Path
        Output file; written to a temporary name and renamed into place.
    frames : int
        Number of frames, evenly spaced in time over the schedule.

    Returns
    -------
    Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    from chart.plot import draw_arms, draw_chart, draw_paths

    path = Path(path)
    trajectory = result.trajectory
    picks = np.linspace(0, len(trajectory.t) - 1, frames).round().astype(int)
    fig, (ax_arms, ax_chart) = plt.subplots(1, 2, figsize=(10, 4.6))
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

    animation = FuncAnimation(fig, frame, frames=frames, blit=False)
    temporary = path.with_name(f".{path.stem}.tmp.gif")
    path.parent.mkdir(parents=True, exist_ok=True)
    animation.save(temporary, writer=PillowWriter(fps=FPS))
    plt.close(fig)
    temporary.replace(path)
    return path


def _workspace_limits(result: Result) -> tuple[tuple[float, float], tuple[float, float]]:
    points = [np.asarray(arm.base) for arm in result.scenario.arms]
    for robot in result.scenario.robots:
        points.extend(robot.path.points(np.linspace(0, 1, 50)))
    pts = np.asarray(points)
    reach = max(sum(arm.links) for arm in result.scenario.arms) * 0.25
    return (pts[:, 0].min() - reach, pts[:, 0].max() + reach), (pts[:, 1].min() - reach, pts[:, 1].max() + reach)
