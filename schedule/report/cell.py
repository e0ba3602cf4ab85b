"""A verified schedule of a cell of N arms, and its outputs: ``trajectory.csv``, ``summary.json``, ``charts.png``,
``handshakes.json`` and the ROS 2 messages.

The outputs extend the two-arm ones to N arms (SCENARIO.md): the CSV has
``t, s1 ... sN``, then every robot's joint positions, then velocities, then
accelerations, robot by robot; the summary has the two-arm keys that mean
the same for a cell, and the cell's own (``start_times``, ``pairs``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from ...chart.cell import Cell
from ...chart.coordination import CoordinationChart
from ...errors import PlanningError
from ...version import coordchart_version
from ..execution.handshakes import Handshake, delay_handshakes, handshakes_json, wait_for_cycle
from ..execution.margin import timing_margin
from ..io.files import FigureLayout, Output, Writer, figure_writer, json_writer, trajectory_writer
from ..model.motion import CurveMotion, IndependentMotion
from ..model.provenance import Provenance
from ..model.trajectory import Trajectory
from ..model.verification import Verification
from .result import rounded_duration

#: ``summary.json``'s ``schema_version`` for a cell (the two-arm summary's, with the cell's keys).
SCHEMA_VERSION = 3
#: The cell planner's first step in ``provenance``, and its ``method`` if no later step improves on it.
METHOD = "start times"
#: The provenance of a start-time schedule.
START_TIMES = Provenance.start(METHOD, solver="HiGHS")


@dataclass(frozen=True)
class CellPlan:
    """A verified schedule of a cell.

    Parameters
    ----------
    cell : Cell
    motion : IndependentMotion or CurveMotion
        Every arm on its own law, each started at its own time, or every arm along the time-domain NLP's curve,
        as sampled (stretched onto the ``dt`` grid).
    trajectory : Trajectory
        ``s`` (n, N); ``q``, ``qd``, ``qdd`` (n, 2 N), robot by robot.
    robot_durations : tuple of float
        Each arm alone, ``T_k*``, s.
    robot_bounds : tuple of float
        Each arm alone, a proven lower bound on its time, s (at most ``T_k*``).
    charts : dict
        The charts of the pairs that can collide, by arm indices ``(i, j)`` from 0.
    pair_bounds : dict
        Their chart lower bounds, s, by the same keys.
    verification : dict
        Every pair's :class:`Verification` (planned motion and samples), by the same keys.
    baselines : dict
        ``sequential`` and ``min_delay`` in their best orders: ``(duration or None, order of robot numbers)``.
    dt : float
        Sample step, s.
    provenance : Provenance
        The steps that made the schedule: the start times, then the time-domain NLP if it won.
    """

    cell: Cell
    motion: IndependentMotion | CurveMotion
    trajectory: Trajectory
    robot_durations: tuple[float, ...]
    robot_bounds: tuple[float, ...]
    charts: dict[tuple[int, int], CoordinationChart]
    pair_bounds: dict[tuple[int, int], float]
    verification: dict[tuple[int, int], Verification]
    baselines: dict[str, tuple[float | None, tuple[int, ...]]]
    dt: float
    provenance: Provenance = START_TIMES

    @property
    def duration(self) -> float:
        """The exported trajectory's duration, s."""
        return self.trajectory.duration

    @property
    def start_times(self) -> tuple[float, ...]:
        """When each arm sets off in the exported motion, s."""
        return tuple(law.start for law in self.motion.laws)

    @property
    def arms_alone_bound(self) -> float:
        """``max_k T_k*``, s: no arm can be faster than alone."""
        return max(self.robot_durations)

    @property
    def chart_lower_bound(self) -> float:
        """The largest pairwise chart lower bound, s: every pair of a cell schedule is a two-arm schedule (and
        at least every arm's own proven bound, for the arms no other can collide with)."""
        return max(*self.pair_bounds.values(), *self.robot_bounds)

    @property
    def optimality_gap(self) -> float:
        """``duration / chart_lower_bound - 1``."""
        return self.duration / self.chart_lower_bound - 1.0

    @property
    def min_clearance(self) -> float:
        """Least link-surface gap over every pair, length unit."""
        return min(v.min_clearance for v in self.verification.values())

    @cached_property
    def timing_margin(self) -> float:
        """The least timing margin over the pairs that can collide, s (``inf`` if none can)."""
        margins = [
            timing_margin(self.cell.pair(i, j), chart, self.motion.pair(i, j)) for (i, j), chart in self.charts.items()
        ]
        return min(margins, default=float("inf"))

    @cached_property
    def handshakes(self) -> list[Handshake]:
        """Wait conditions that keep every pair clear whatever the timing, and cannot deadlock
        (:func:`~coordchart.schedule.execution.handshakes.delay_handshakes`).

        Raises
        ------
        PlanningError
            Their wait-for graph has a cycle. A start-time plan meets every condition before it is needed, so
            its graph has none; a plan that cuts a box's corner (the time-domain NLP's) is refused by the
            planner if its graph has one.
        """
        found = delay_handshakes(self.charts, self.motion.laws)
        cycle = wait_for_cycle(found)
        if cycle is not None:
            robots = ", ".join(f"robot {k}" for k in cycle)
            raise PlanningError(f"the handshakes of {robots} could wait on each other in a cycle")
        return found

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` object of a cell."""
        sequential = self.baselines["sequential"][0]
        return {
            "coordchart_version": coordchart_version(),
            "schema_version": SCHEMA_VERSION,
            "duration": self.duration,
            "lower_bound": rounded_duration(self.arms_alone_bound),
            "chart_lower_bound": rounded_duration(self.chart_lower_bound),
            "optimality_gap": round(self.optimality_gap, 9),
            "sequential": rounded_duration(sequential),
            "baselines": {name: rounded_duration(value) for name, (value, _) in self.baselines.items()},
            "baseline_orders": {name: list(order) for name, (_, order) in self.baselines.items()},
            "min_clearance": self.min_clearance,
            "method": self.provenance.method,
            "provenance": self.provenance.as_list(),
            "dt": self.dt,
            "scenario": self.cell.name,
            "scenario_path": None if self.cell.source is None else str(self.cell.source),
            "arms": self.cell.size,
            "robot_optimal_durations": [rounded_duration(d) for d in self.robot_durations],
            "robot_lower_bounds": [rounded_duration(d) for d in self.robot_bounds],
            "start_times": [rounded_duration(d) for d in self.start_times],
            "verification": functools.reduce(Verification.joined, self.verification.values()).as_dict(),
            "pairs": [self._pair_summary(pair) for pair in self.verification],
            "timing_margin": self.timing_margin,
        }

    def _pair_summary(self, pair: tuple[int, int]) -> dict[str, Any]:
        i, j = pair
        return {
            "robots": [i + 1, j + 1],
            "chart_lower_bound": rounded_duration(self.pair_bounds.get(pair)),
            "min_clearance": self.verification[pair].min_clearance,
        }

    def outputs(
        self,
        folder: str | Path,
        figures: bool = True,
        handshakes: bool = False,
        ros: str | Path | None = None,
        ros_start: float = 0.0,
    ) -> list[Output]:
        """``trajectory.csv``, ``summary.json``, with ``figures`` ``charts.png``, with ``handshakes``
        ``handshakes.json`` in ``folder``, and the ROS 2 messages in ``ros`` (stamped ``ros_start``, s)."""
        folder = Path(folder)
        files: list[Output] = [
            (folder / "trajectory.csv", trajectory_writer(self.trajectory)),
            (folder / "summary.json", json_writer(self.summary())),
        ]
        if handshakes:
            document = handshakes_json(self.cell, self.timing_margin, self.handshakes)
            files.append((folder / "handshakes.json", json_writer(document)))
        if ros is not None:
            from ..io.ros import ros_outputs

            files += ros_outputs(self.cell, self.trajectory, ros, ros_start)
        if figures:
            files += self.figures(folder)
        return files

    def figures(self, folder: str | Path, smooth: bool = False) -> list[tuple[Path, Writer]]:
        """``charts.png`` in ``folder``, the schedule on every interacting pair's chart (none without a pair).

        Raises
        ------
        ValueError
            ``smooth``: a cell has no jerk-limited schedule.
        """
        if smooth:
            raise ValueError("a cell has no jerk-limited schedule to draw")
        if not self.charts:
            return []
        numbered = [((i + 1, j + 1), chart) for (i, j), chart in sorted(self.charts.items())]
        return [(Path(folder) / "charts.png", charts_writer(numbered, self))]


def charts_writer(charts: list[tuple[tuple[int, int], CoordinationChart]], plan: CellPlan | None = None):
    """A writer of ``charts.png``: one panel per pair (robot numbers from 1), with the plan's curve on it if given."""
    from ...chart.plot import draw_chart, draw_curve

    columns = min(len(charts), 3)
    rows = -(-len(charts) // columns)

    def draw(axes) -> None:
        panels = np.ravel(axes)
        for ax, ((i, j), chart) in zip(panels, charts, strict=False):
            draw_chart(chart, ax, robots=(i, j))
            ax.set_title(f"robot {i} and robot {j}")
            if plan is not None:
                s = plan.trajectory.s
                draw_curve(s[:, i - 1], s[:, j - 1], ax, color="tab:blue", lw=2)
                ax.legend(
                    handles=ax.lines[-1:], labels=[f"schedule, {plan.duration:.4f} s"], loc="lower right", fontsize=8
                )
        for ax in panels[len(charts) :]:
            ax.set_visible(False)

    return figure_writer(draw, charts_layout(rows, columns))


#: Inches of one panel of ``charts.png``, and around and between its square charts: a y label and its tick
#: labels at the left, an x label below, a title above.
PANEL, LEFT, RIGHT, BOTTOM, TOP, BETWEEN_COLUMNS, BETWEEN_ROWS = 4.2, 0.65, 0.2, 0.55, 0.35, 0.8, 0.9


def charts_layout(rows: int, columns: int) -> FigureLayout:
    """The layout of ``charts.png``, its margins fixed (in inches, as shares of the figure): it is drawn once."""
    width, height = PANEL * columns, PANEL * rows
    plot_width = (width - LEFT - RIGHT - (columns - 1) * BETWEEN_COLUMNS) / columns
    plot_height = (height - BOTTOM - TOP - (rows - 1) * BETWEEN_ROWS) / rows
    margins = {
        "left": LEFT / width,
        "right": 1.0 - RIGHT / width,
        "bottom": BOTTOM / height,
        "top": 1.0 - TOP / height,
        "wspace": BETWEEN_COLUMNS / plot_width,
        "hspace": BETWEEN_ROWS / plot_height,
    }
    return FigureLayout((rows, columns), (width, height), tuple(margins.items()))
