"""The result of :func:`~coordchart.schedule.pipeline.solve.solve`: the chosen schedule, its alternatives and bounds.

A :class:`Result` also writes its outputs and draws its figures.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cached_property, partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ...chart.coordination import CoordinationChart
from ...chart.scenario import Scenario
from ...version import coordchart_version
from ..checking.verify import link_surface_distance
from ..execution.handshakes import PAIRS as HANDSHAKE_PAIRS
from ..execution.handshakes import handshakes as find_handshakes
from ..execution.handshakes import handshakes_json
from ..execution.margin import timing_margin
from ..io.files import (
    FigureLayout,
    Output,
    Writer,
    commit_all,
    figure_writer,
    json_writer,
    new_figure,
    trajectory_writer,
)
from ..model.candidate import Candidate
from ..model.provenance import Provenance
from ..model.trajectory import Trajectory
from ..model.verification import Verification
from ..planning.baselines import BASELINES

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from ..planning.jerk.plan import JerkPlan
    from ..planning.nlp.common import NlpSolution
    from ..planning.nlp.time_domain import ArmTimeLaws

#: Colours of the schedules not chosen (the chosen one alone is red).
OTHER_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")

#: Size (inches) and margins (shares) of the chart figure: the square chart at the left, its legend beside it.
CHART_LAYOUT = FigureLayout(size=(9.5, 6.0), margins=(("left", 0.07), ("right", 0.63), ("bottom", 0.09), ("top", 0.94)))
#: Colours of joint 1 and joint 2 in the joints figure.
JOINT_COLOURS = ("tab:blue", "tab:orange")
#: Most intervals between the value ticks of a joints plot.
JOINT_TICKS = 4
#: Size and margins of the joints figure (3 x 2 plots).
JOINTS_LAYOUT = FigureLayout(
    (3, 2),
    (11.0, 8.5),
    (("left", 0.06), ("right", 0.985), ("bottom", 0.06), ("top", 0.93), ("wspace", 0.16), ("hspace", 0.3)),
    share_x=True,
)
#: Version of the ``summary.json`` layout (CHANGELOG.md): 3 makes ``method`` the short name of the last step and
#: adds ``provenance``, the steps that made the schedule.
SCHEMA_VERSION = 3


def rounded_duration(duration: float | None) -> float | None:
    """A duration to 1e-9 s (its float noise is not information); ``summary.json`` writes a non-finite one as
    null."""
    return None if duration is None else round(duration, 9)


@dataclass(frozen=True)
class Result:
    """The fastest verified coordination of a scenario, in the scipy ``OptimizeResult`` spirit.

    Parameters
    ----------
    scenario : Scenario
    chart : CoordinationChart
    best : Candidate
        The returned schedule (jerk-limited when the scenario has a ``jerk_limit``).
    robot_durations : tuple of float
        ``(T1*, T2*)``, each arm's own time-optimal duration, s (within 0.01 % of the continuous optimum).
    chart_lower_bound : float
        A proven lower bound on every schedule from the chart obstacles
        (:func:`coordchart.schedule.planning.chart_bound.chart_lower_bound`), s.
    candidates : tuple of Candidate
        Every verified schedule, fastest first.
    rejected : dict
        Label (:attr:`~coordchart.schedule.model.provenance.Provenance.label`) -> why that schedule gave
        no verified candidate.
    nlp : tuple of NlpSolution
        Solver statistics of each NLP solve.
    stages : dict
        Wall time per stage (chart, toppra, baselines, search, nlp, verification), s.
    dt : float
        Sample step, s.
    jerk : JerkPlan or None
        The jerk-limited schedule and its cost, when the scenario has a ``jerk_limit`` or it was asked for.
    """

    scenario: Scenario
    chart: CoordinationChart
    best: Candidate
    robot_durations: tuple[float, float]
    chart_lower_bound: float
    candidates: tuple[Candidate, ...]
    rejected: dict[str, str]
    nlp: tuple[NlpSolution | ArmTimeLaws, ...]
    stages: dict[str, float]
    dt: float
    jerk: JerkPlan | None = None
    success: bool = True
    status: int = 0
    message: str = "a verified collision-free coordination was found"

    @property
    def duration(self) -> float:
        """Duration of the exported trajectory, s."""
        return self.best.duration

    @property
    def trajectory(self) -> Trajectory:
        """The chosen schedule's samples."""
        return self.best.trajectory

    @property
    def verification(self) -> Verification:
        """The chosen schedule's verification figures."""
        return self.best.verification

    @property
    def arms_alone_bound(self) -> float:
        """``max(T1*, T2*)``: the slowest arm alone on its own time-optimal law, a bound no schedule beats, s.

        Weaker than :attr:`chart_lower_bound`, which also prices the chart
        obstacles; ``summary.json`` calls it ``lower_bound``.
        """
        return max(self.robot_durations)

    @property
    def optimality_gap(self) -> float:
        """``duration / chart_lower_bound - 1``: at most this share could any schedule gain."""
        return self.duration / self.chart_lower_bound - 1.0

    @property
    def method(self) -> str:
        """Short name of how the chosen schedule was made: a baseline's name, or the last planning step's."""
        return self.best.method

    @property
    def provenance(self) -> Provenance:
        """Every step that made the chosen schedule, first to last, each with its parameters."""
        return self.best.provenance

    def __repr__(self) -> str:
        """A few lines: the schedule, its bounds, how it was made and what was tried."""
        return (
            f"<Result {self.scenario.name}: {self.duration:.4f} s by {self.method}, verified "
            f"{'yes' if self.verification.passed else 'no'}\n"
            f"  bounds: chart {self.chart_lower_bound:.4f} s (gap {100 * self.optimality_gap:.2f} %), "
            f"arms alone {self.arms_alone_bound:.4f} s\n"
            f"  made by: {self.provenance.label}\n"
            f"  {len(self.candidates)} verified candidates, {len(self.rejected)} rejected, dt {self.dt:g} s>"
        )

    def baseline(self, name: str) -> float | None:
        """Verified duration of a baseline, or ``None`` if it gave no verified schedule."""
        return next((c.duration for c in self.candidates if c.name == name), None)

    @property
    def baselines(self) -> dict[str, float | None]:
        """Every baseline's verified duration (``None``: not possible here)."""
        return {name: self.baseline(name) for name in BASELINES}

    @property
    def sequential(self) -> float | None:
        """The better of the two one-after-the-other schedules, or ``None``."""
        durations = [
            d for d in (self.baseline("sequential_robot1_first"), self.baseline("sequential_robot2_first")) if d
        ]
        return min(durations) if durations else None

    @cached_property
    def timing_margin(self) -> float:
        """How late or early each arm may run, independently, without losing the clearance, s
        (:func:`coordchart.schedule.execution.margin.timing_margin`; ``inf`` on a free chart)."""
        return timing_margin(self.scenario, self.chart, self.best.motion)

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` object (a ``jerk`` block only with a jerk plan).

        ``duration`` is the exported trajectory's last time, exactly; the other durations are
        rounded to 1e-9 s (their float noise is not information).
        """
        summary = {
            "coordchart_version": coordchart_version(),
            "schema_version": SCHEMA_VERSION,
            "duration": self.duration,
            "lower_bound": rounded_duration(self.arms_alone_bound),
            "chart_lower_bound": rounded_duration(self.chart_lower_bound),
            "optimality_gap": round(self.optimality_gap, 9),
            "sequential": rounded_duration(self.sequential),
            "baselines": {name: rounded_duration(d) for name, d in self.baselines.items()},
            "min_clearance": self.verification.min_clearance,
            "sampled_min_clearance": float(link_surface_distance(self.scenario, self.trajectory.q).min()),
            "method": self.method,
            "provenance": self.provenance.as_list(),
            "dt": self.dt,
            "scenario": self.scenario.name,
            "scenario_path": None if self.scenario.source is None else str(self.scenario.source),
            "robot_optimal_durations": [rounded_duration(d) for d in self.robot_durations],
            "verification": self.verification.as_dict(),
            "candidates": {c.name: rounded_duration(c.duration) for c in self.candidates},
            "rejected": self.rejected,
            "nlp": [
                {
                    "formulation": s.formulation,
                    "success": s.success,
                    "status": s.status,
                    "iterations": s.iterations,
                    "seconds": s.seconds,
                    "estimated_duration": s.duration,
                }
                for s in self.nlp
            ],
            "stage_seconds": self.stages,
            "timing_margin": self.timing_margin,
        }
        if self.jerk is not None:
            summary["jerk"] = self.jerk.as_dict()
        return summary

    def outputs(
        self,
        folder: str | Path,
        handshakes: bool = False,
        ros: str | Path | None = None,
        smooth: bool = False,
        ros_start: float = 0.0,
    ) -> list[Output]:
        """``trajectory.csv``, ``summary.json`` (and ``handshakes.json``, and with ``smooth`` the jerk-limited
        ``trajectory_smooth.csv``) in ``folder``, and with ``ros`` the ROS 2 export in that folder
        (:func:`~coordchart.schedule.io.ros.ros_outputs`), as outputs for
        :func:`~coordchart.schedule.io.files.commit_all`."""
        folder = Path(folder)
        files: list[Output] = [
            (folder / "trajectory.csv", trajectory_writer(self.trajectory)),
            (folder / "summary.json", json_writer(self.summary())),
        ]
        if smooth:
            if self.jerk is None:
                raise ValueError("no jerk-limited schedule to write: solve with smooth=True")
            files.append((folder / "trajectory_smooth.csv", trajectory_writer(self.jerk.candidate.trajectory)))
        if handshakes:
            found = find_handshakes(self.chart, self.best.motion, HANDSHAKE_PAIRS)
            document = handshakes_json(self.scenario, self.timing_margin, found)
            files.append((folder / "handshakes.json", json_writer(document)))
        if ros is not None:
            from ..io.ros import ros_outputs

            files.extend(ros_outputs(self.scenario, self.trajectory, ros, ros_start))
        return files

    def figures(self, folder: str | Path, smooth: bool = False) -> list[tuple[Path, Writer]]:
        """The command's default figures in ``folder``: ``chart.png`` and ``joints.png`` (and with ``smooth``
        ``joints_smooth.png``), laid out by fixed margins so that each is drawn once."""
        folder = Path(folder)
        files: list[tuple[Path, Writer]] = [
            (folder / "chart.png", figure_writer(self.plot_chart, CHART_LAYOUT)),
            (folder / "joints.png", figure_writer(self.plot_joints, JOINTS_LAYOUT)),
        ]
        if smooth:
            draw = partial(self.plot_joints, smooth=True)
            smoothed = figure_writer(draw, JOINTS_LAYOUT)
            files.append((folder / "joints_smooth.png", smoothed))
        return files

    def write(
        self, folder: str | Path, handshakes: bool = False, ros: str | Path | None = None, ros_start: float = 0.0
    ) -> list[Path]:
        """Write :meth:`outputs` atomically: all of them or none."""
        return commit_all(self.outputs(folder, handshakes, ros, ros_start=ros_start))

    def to_csv(self, path: str | Path) -> Path:
        """Write the chosen trajectory as ``trajectory.csv`` (atomically)."""
        return commit_all([(Path(path), trajectory_writer(self.trajectory))])[0]

    def to_json(self, path: str | Path) -> Path:
        """Write :meth:`summary` as JSON (atomically)."""
        return commit_all([(Path(path), json_writer(self.summary()))])[0]

    def plot(self) -> np.ndarray:
        """One figure: the chart with the schedules (left) and the joint positions, velocities and accelerations.

        Returns
        -------
        ndarray of Axes, shape (3, 3)
            ``[:, 0]`` share the chart; ``[:, 1:]`` are :meth:`plot_joints`.
        """
        import matplotlib.pyplot as plt

        fig = plt.figure(figsize=(18, 8.5), layout="constrained")
        grid = fig.add_gridspec(3, 3)
        chart_ax = fig.add_subplot(grid[:, 0])
        joint_axes = np.array([[fig.add_subplot(grid[r, c]) for c in (1, 2)] for r in range(3)])
        self.plot_chart(chart_ax)
        self.plot_joints(joint_axes)
        return np.array([[chart_ax, *row] for row in joint_axes])

    def plot_chart(self, ax: Axes | None = None, baselines: bool = True) -> Axes:
        """The chart with the chosen curve (thick) and the other verified schedules, the legend beside it.

        Without ``ax`` the figure is made wide enough for the legend, so a
        plain ``ax.figure.savefig(...)`` keeps it whole.
        """
        from ...chart.plot import draw_chart, draw_curve, wrapped

        if ax is None:
            ax = new_figure(CHART_LAYOUT, pyplot=True)[1]
        ax.set_anchor("W")  # the square chart at the left of its box, the legend in the room beside it
        ax = draw_chart(self.chart, ax)
        others = self.candidates[1:] if baselines else ()
        # The others unclipped, dashed and above the chosen curve, so a schedule running along the frame (one
        # arm waits) or close to the chosen one stays visible.
        curves = [
            (
                c,
                f"{c.provenance.steps[-1].label} ({c.duration:.3f} s)",
                {"lw": 1.2, "color": colour, "ls": "--", "zorder": 3},
            )
            for c, colour in zip(others, itertools.cycle(OTHER_COLOURS))
        ]
        curves.append(
            (
                self.best,
                f"{self.provenance.steps[-1].label} ({self.duration:.3f} s), chosen",
                {"lw": 3, "color": "tab:red"},
            )
        )
        for candidate, label, style in curves:
            s = candidate.trajectory.s
            draw_curve(s[:, 0], s[:, 1], ax, label=wrapped(label), clip_on=False, **style)
        # The bounds are durations, not curves: legend entries without a line, so the chart says what nothing beats.
        for text in (
            f"chart lower bound {self.chart_lower_bound:.3f} s: no schedule is faster "
            f"(the chosen one is {100 * self.optimality_gap:.2f} % above it)",
            f"max(T1*, T2*) {self.arms_alone_bound:.3f} s: each arm alone",
        ):
            ax.plot([], [], " ", label=wrapped(text))
        # Beside the chart rather than on it: no curve hides under the legend.
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
        return ax

    def plot_joints(self, axes: np.ndarray | None = None, smooth: bool = False) -> np.ndarray:
        """Joint positions, velocities and accelerations of both arms against their limits.

        Parameters
        ----------
        axes : ndarray of Axes, shape (3, 2), optional
            Rows position, velocity, acceleration; columns robot 1, robot 2.
        smooth : bool
            Draw the jerk-limited motion (``trajectory_smooth.csv``) rather than the returned schedule.

        Returns
        -------
        ndarray of Axes, shape (3, 2)

        Raises
        ------
        ValueError
            ``smooth`` without a jerk-limited schedule (solve with ``smooth=True``).
        """
        if smooth and self.jerk is None:
            raise ValueError("no jerk-limited schedule to draw: solve with smooth=True")
        if axes is None:
            axes = new_figure(JOINTS_LAYOUT, pyplot=True)[1]
        trajectory = self.jerk.candidate.trajectory if smooth and self.jerk is not None else self.trajectory
        for i, arm in enumerate(self.scenario.arms):
            rows = (
                ("position", trajectory.q, arm.joint_limits, "rad"),
                ("velocity", trajectory.qd, [(-v, v) for v in arm.velocity_limit], "rad/s"),
                ("acceleration", trajectory.qdd, [(-a, a) for a in arm.acceleration_limit], "rad/s²"),
            )
            for ax, (name, values, limits, unit) in zip(axes[:, i], rows, strict=True):
                _draw_joint_row(ax, trajectory.t, values[:, 2 * i : 2 * i + 2], limits)
                # A fixed title height: placing titles clear of tick labels measures every tick.
                ax.set_title(f"robot {i + 1} {name}", y=1.0, pad=4)
                ax.set_ylabel(unit)
        for ax in axes[-1]:
            ax.set_xlabel("t (s)")
        _joints_legend(axes[0, 0])
        return axes


def _draw_joint_row(ax: Axes, t: np.ndarray, values: np.ndarray, limits) -> None:
    """Both joints of one arm against time, each with its (lo, hi) limit lines if it has limits.

    At most :data:`JOINT_TICKS` intervals between value ticks: enough to read a plot this size, and every tick
    is a few artists to build and draw.
    """
    from matplotlib.ticker import MaxNLocator

    ax.yaxis.set_major_locator(MaxNLocator(JOINT_TICKS, steps=[1, 2, 5, 10]))
    for j in range(2):
        line = ax.plot(t, values[:, j], color=JOINT_COLOURS[j])[0]
        if limits is not None:
            lo, hi = limits[j]
            ax.axhline(hi, color=line.get_color(), ls=":", lw=0.8)
            ax.axhline(lo, color=line.get_color(), ls=":", lw=0.8)


def _joints_legend(ax: Axes) -> None:
    """One legend for the whole grid, at its top right: every plot draws the same joints the same way."""
    from matplotlib.layout_engine import ConstrainedLayoutEngine
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=c) for c in JOINT_COLOURS] + [Line2D([], [], color="0.4", ls=":", lw=0.8)]
    figure = ax.figure
    outside = isinstance(figure.get_layout_engine(), ConstrainedLayoutEngine)
    figure.legend(
        handles,
        ["joint 1", "joint 2", "limits (dotted, in the joint's colour)"],
        loc="outside upper right" if outside else "upper right",
        ncol=3,
        fontsize=8,
        frameon=False,
    )
