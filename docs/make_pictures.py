"""Redraw the README's pictures from the current code: ``make pictures``.

Writes ``docs/chart_corridor.png`` (the corridor chart with its schedules)
and ``docs/animation_frame.png`` (one frame of ``coordchart solve --animate``).
"""

from __future__ import annotations

from pathlib import Path

from coordchart.chart import bundled_scenario_path, load_scenario
from coordchart.schedule import solve
from coordchart.schedule.io.files import commit_all, figure_writer
from coordchart.schedule.report.animation import draw_frame

HERE = Path(__file__).parent


def main() -> None:
    """Solve the corridor and write both pictures (atomically)."""
    result = solve(load_scenario(bundled_scenario_path("corridor")))
    written = commit_all(
        [
            (HERE / "chart_corridor.png", figure_writer(result.plot_chart, size=(9.5, 6))),
            (
                HERE / "animation_frame.png",
                figure_writer(lambda axes: draw_frame(result, axes, 0.45), (1, 2), (10, 4.6)),
            ),
        ]
    )
    print("wrote " + ", ".join(str(p) for p in written))


if __name__ == "__main__":
    main()
