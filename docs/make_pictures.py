"""Draw every picture of the README and the documentation site into ``docs/pictures/``.

Run from the repository root::

    MPLBACKEND=Agg python docs/make_pictures.py

Each picture is one PNG of about 7 x 5 inches at 110 dpi, saved with
``bbox_inches="tight"`` so that no legend or title is cut. The script uses the
public API (``coordchart.load_scenario``, ``coordchart.bundled_scenario_path``,
``coordchart.solve``, the ``Result`` methods and attributes, ``coordchart.chart``
and ``coordchart.chart.plot``); the few internal names it needs are kept in the
marked section right below, and nowhere else.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import coordchart
import matplotlib.pyplot as plt
import numpy as np
from coordchart.chart import (
    Arm,
    VirtualObstacle,
    build_chart,
    links_obstacle,
    point_case,
    point_virtual_obstacle,
    segment_obstacle,
)
from coordchart.chart.plot import (
    draw_arm,
    draw_arms,
    draw_chart,
    draw_curve,
    draw_point_virtual_obstacle,
    draw_virtual_obstacle,
    label_workspace,
)
from coordchart.schedule.execution import handshakes as find_handshakes
from coordchart.schedule.execution.handshakes import PAIRS
from matplotlib.patches import Patch

OUT = Path(__file__).resolve().parent / "pictures"
SIZE = (7.0, 5.0)
DPI = 110
#: The seed paper's arm (its Figs. 3-6): l1 = 37 cm, l2 = 23 cm, line links, base at the origin.
SEED_ARM = Arm("seed arm", (0.0, 0.0), (37.0, 23.0))


def polar(r: float, degrees: float) -> np.ndarray:
    """The point at distance ``r`` from the origin, ``degrees`` clockwise from +y (the seed's convention)."""
    return r * np.array([np.sin(np.radians(degrees)), np.cos(np.radians(degrees))])


def save(fig: plt.Figure, name: str) -> None:
    """Write one picture and close it."""
    path = OUT / name
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    print(f"wrote {path}")


def touching_pose(arm: Arm, p: np.ndarray) -> np.ndarray:
    """Joint angles of one pose of ``arm`` whose links pass through ``p``: its tip on the first curve of V(p)."""
    curve = point_virtual_obstacle(arm, p).curves[0]
    return arm.inverse(curve[len(curve) // 3])


def virtual_obstacle_point() -> None:
    """V(p) of a point obstacle in the seed's case 3 (its Fig. 4b), with a pose touching p by each link."""
    p = polar(28.0, 45.0)
    fig, ax = plt.subplots(figsize=SIZE)
    draw_point_virtual_obstacle(SEED_ARM, p, ax)
    first, second = point_virtual_obstacle(SEED_ARM, p).curves
    draw_arm(SEED_ARM, SEED_ARM.inverse(first[len(first) // 3]), ax, colour="tab:blue")
    draw_arm(SEED_ARM, SEED_ARM.inverse(second[2 * len(second) // 3]), ax, colour="tab:green")
    ax.plot(*p, "kx", ms=11, mew=2.5, zorder=6)
    ax.plot([], [], color="tab:red", lw=2, label="V(p): tip positions at which the arm touches p")
    ax.plot([], [], "kx", ms=9, mew=2.5, label="p, the point obstacle (28 cm, 45°)")
    ax.plot([], [], "o-", color="tab:blue", ms=3, label="link 1 through p: tip on the half circle")
    ax.plot([], [], "o-", color="tab:green", ms=3, label="link 2 through p: tip on the inner curve")
    ax.plot([], [], color="0.6", lw=0.8, label="the arm's reach (l1 - l2 and l1 + l2)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    ax.set_xlim(-25.0, 62.0)
    ax.set_ylim(-15.0, 62.0)
    ax.set_title(f"virtual obstacle of a point (case {point_case(SEED_ARM, p)}, seed Fig. 4b)")
    label_workspace(ax, "cm")
    save(fig, "virtual_obstacle_point.png")


def point_cases() -> None:
    """The seed's cases 2, 3 and 4 of a point obstacle (its Figs. 3b, 4b, 5b) side by side."""
    fig, axes = plt.subplots(1, 3, figsize=(12.0, 4.6), layout="constrained")
    notes = {2: "only link 1 can touch p", 3: "links 1 and 2 can touch p", 4: "only link 2 can touch p"}
    for ax, r in zip(axes, (5.29, 28.0, 45.0), strict=True):
        p = polar(r, 45.0)
        draw_point_virtual_obstacle(SEED_ARM, p, ax)
        draw_arm(SEED_ARM, touching_pose(SEED_ARM, p), ax, colour="tab:blue", alpha=0.8)
        ax.plot(*p, "kx", ms=10, mew=2.5, zorder=6)
        case = point_case(SEED_ARM, p)
        ax.set_title(f"case {case}: p = ({r} cm, 45°)\n{notes[case]}", fontsize=10)
        label_workspace(ax, "cm")
    axes[0].legend(
        handles=[
            Patch(color="tab:red", label="V(p)"),
            plt.Line2D([], [], color="k", marker="x", ls="", label="p"),
            plt.Line2D([], [], color="tab:blue", marker="o", ms=3, label="a pose touching p"),
        ],
        loc="lower left",
        fontsize=8,
    )
    save(fig, "point_cases.png")


def virtual_obstacle_line() -> None:
    """V(A) of the straight line y = 29 cm (the seed's Fig. 6b): the union of V(p) over its points."""
    line = VirtualObstacle(SEED_ARM, segment_obstacle([-70.0, 29.0], [70.0, 29.0]))
    fig, ax = plt.subplots(figsize=SIZE)
    draw_virtual_obstacle(line, ax)
    handles = [
        Patch(color="tab:red", alpha=0.35, label="V(A): tips at which the arm touches the line"),
        plt.Line2D([], [], color="k", lw=2, label="A, the line y = 29 cm"),
        plt.Line2D([], [], color="0.6", lw=0.8, label="the arm's reach"),
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    ax.set_title("virtual obstacle of a line (seed Fig. 6b)")
    label_workspace(ax, "cm")
    save(fig, "virtual_obstacle_line.png")


def virtual_obstacle_links(scenario, chart) -> None:
    """The seed's Fig. 8: robot 1's links at s1 = 1, grown, as the obstacle of robot 2 shrunk to its tip."""
    arm1, arm2 = scenario.arms
    s1 = 1.0
    grown = links_obstacle(arm1, scenario.robots[0].positions([s1])[0], arm1.radius + scenario.clearance)
    fig, ax = plt.subplots(figsize=SIZE)
    draw_virtual_obstacle(VirtualObstacle(arm2, grown), ax)
    pts = scenario.robots[1].path.points(np.linspace(0.0, 1.0, 600))
    ax.plot(pts[:, 0], pts[:, 1], "k--", lw=1)
    draw_arms(scenario, s1, 0.0, ax, alpha=0.6)
    for lo, hi in chart.intervals[-1]:
        seg = scenario.robots[1].path.points(np.linspace(lo, hi, 50))
        ax.plot(seg[:, 0], seg[:, 1], color="k", lw=4, solid_capstyle="butt")
        for end, name in ((lo, "s2 start"), (hi, "s2 end")):
            ax.annotate(
                f"{name} = {end:.2f}",
                scenario.robots[1].path.points([end])[0],
                xytext=(8, 0),
                textcoords="offset points",
                fontsize=8,
                va="center",
            )
    handles = [
        Patch(color="tab:red", alpha=0.35, label="V(robot 1's links): robot 2 tips that collide"),
        Patch(color="k", alpha=0.6, label="robot 1's links, grown by the radii and clearance"),
        plt.Line2D([], [], color="k", ls="--", lw=1, label="robot 2's path"),
        plt.Line2D([], [], color="k", lw=4, label="collision segment: the chart's column s1 = 1"),
        plt.Line2D([], [], color="tab:blue", marker="o", ms=3, label="robot 1 at its goal, s1 = 1"),
        plt.Line2D([], [], color="tab:orange", marker="o", ms=3, label="robot 2 at its start, s2 = 0"),
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    ax.set_xlim(-8.0, 80.0)
    ax.set_ylim(-8.0, 62.0)
    label_workspace(ax, "cm")
    ax.set_title(f"virtual obstacle of robot 1's links ({scenario.name}, s1 = 1)")
    save(fig, "virtual_obstacle_links.png")


def chart_obstacles(chart) -> None:
    """The coordination chart with its obstacles (the seed's Fig. 9)."""
    fig, ax = plt.subplots(figsize=SIZE)
    draw_chart(chart, ax)
    ax.legend(loc="lower right", fontsize=8)
    save(fig, "chart_obstacles.png")


def monotone_schedules(scenario) -> None:
    """Curves on a chart (the seed's Fig. 10): one arm after the other, both moving, and one going back."""
    chart = build_chart(scenario)
    fig, ax = plt.subplots(figsize=SIZE)
    draw_chart(chart, ax)
    curves = [
        ([0, 1, 1], [0, 0, 1], "robot 1 first, then robot 2", dict(color="tab:blue", lw=3)),
        ([0, 0, 1], [0, 1, 1], "robot 2 first, then robot 1", dict(color="tab:orange", lw=3, ls="--")),
        ([0, 0.45, 0.75, 1], [0, 0.1, 0.35, 1], "both moving, robot 1 passes first", dict(color="tab:green", lw=2.5)),
        ([0, 0.9, 0.7, 1], [0, 0.3, 0.6, 1], "s1 goes back: not allowed", dict(color="tab:purple", lw=2, ls=":")),
    ]
    u = np.linspace(0.0, 1.0, 4000)
    for s1, s2, label, style in curves:
        knots = np.linspace(0.0, 1.0, len(s1))
        clear = scenario.slack(np.interp(u, knots, s1), np.interp(u, knots, s2)).min() >= 0
        if "back" not in label:
            label += " (collision-free)" if clear else " (collides)"
        draw_curve(s1, s2, ax, label=label, clip_on=False, **style)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    ax.set_title(f"curves on the chart: {scenario.name}")
    save(fig, "monotone_schedules.png")


def chart_schedule(result, name: str) -> None:
    """``result.plot_chart()``: the chart with the chosen schedule, the other verified ones and the bounds."""
    fig, ax = plt.subplots(figsize=SIZE)
    result.plot_chart(ax)
    save(fig, name)


def joints(result) -> None:
    """``result.plot_joints()``: joint positions, velocities and accelerations against their limits."""
    fig, axes = plt.subplots(3, 2, figsize=(9.0, 7.5), sharex=True, layout="constrained")
    result.plot_joints(axes)
    fig.suptitle(f"joint profiles: {result.scenario.name}, {result.duration:.3f} s", x=0.02, ha="left")
    save(fig, "joints.png")


def bounds(results) -> None:
    """Durations against the two bounds, for each result: each arm alone, the chart lower bound, the schedules."""
    fig, axes = plt.subplots(len(results), 1, figsize=(7.0, 2.7 * len(results)), layout="constrained")
    for ax, result in zip(np.atleast_1d(axes), results, strict=True):
        t1, t2 = result.robot_durations
        rows = [
            ("robot 1 alone, T1*", t1, "0.7"),
            ("robot 2 alone, T2*", t2, "0.7"),
            ("chart lower bound (proven)", result.chart_lower_bound, "tab:green"),
            (f"{result.method}\n(chosen)", result.duration, "tab:red"),
        ]
        rows += [(c.name, c.duration, "tab:blue") for c in result.candidates[1:]]
        y = np.arange(len(rows))[::-1]
        ax.barh(y, [r[1] for r in rows], color=[r[2] for r in rows], height=0.6)
        for yy, (_, value, _) in zip(y, rows, strict=True):
            ax.text(value, yy, f" {value:.3f} s", va="center", fontsize=8)
        ax.set_yticks(y, [textwrap.fill(r[0], 34) for r in rows], fontsize=7.5)
        ax.axvline(max(t1, t2), color="0.3", ls=":", lw=1)
        ax.set_xlim(0, 1.18 * max(r[1] for r in rows))
        ax.set_title(f"{result.scenario.name} (dotted: max(T1*, T2*), each arm alone)", fontsize=10)
    np.atleast_1d(axes)[-1].set_xlabel("duration (s)")
    save(fig, "bounds.png")


def timing_margin(result) -> None:
    """The least link gap beyond the clearance when robot 2 runs a constant ``lag`` behind robot 1 on the schedule."""
    t, s = result.trajectory.t, result.trajectory.s
    fine = np.linspace(0.0, t[-1], 20 * len(t))
    s1 = np.interp(fine, t, s[:, 0])
    tau = result.timing_margin
    lags = np.linspace(-12 * tau, 12 * tau, 193)
    least = np.array([result.scenario.slack(s1, np.interp(fine - lag, t, s[:, 1])).min() for lag in lags])
    fig, ax = plt.subplots(figsize=SIZE)
    ax.axvspan(
        -2000 * tau,
        2000 * tau,
        color="tab:green",
        alpha=0.15,
        label="shifts two arms can make, each within the timing margin",
    )
    ax.plot(1000 * lags, least, color="tab:red", lw=2, label="least link gap beyond the clearance")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.axvline(0.0, color="0.5", ls=":", lw=1)
    ax.set_xlabel("robot 2 behind (+) or ahead of (−) robot 1's timing, constant shift (ms)")
    ax.set_ylabel("least gap beyond the clearance (cm)")
    ax.set_title(
        f"timing margin of the {result.scenario.name} schedule: {1000 * tau:.4f} ms\n"
        "(below 0 the arms come closer than the clearance)"
    )
    ax.legend(loc="lower center", fontsize=8)
    save(fig, "timing_margin.png")


def handshakes(result) -> None:
    """The handshake staircase on the chart: each handshake forbids one quadrant (notebooks/05_execution.ipynb)."""
    fig, ax = plt.subplots(figsize=SIZE)
    found = find_handshakes(result.chart, result.best.motion, PAIRS)
    grid = np.linspace(0.0, 1.0, 801)
    s1, s2 = np.meshgrid(grid, grid)
    # The union of each arm's forbidden quadrants, shaded once, so that the staircase's steps show.
    for waiting, colour, marker in ((2, "tab:orange", "v"), (1, "tab:purple", "<")):
        mask = np.zeros_like(s1, dtype=bool)
        for c in (c for c in found if c.waiting == waiting):
            if waiting == 2:  # robot 2 may not pass s2 = wait_s before robot 1 has reached s1 = passed_s
                mask |= (s1 < c.passed_s) & (s2 > c.wait_s)
                corner = (c.passed_s, c.wait_s)
            else:
                mask |= (s1 > c.wait_s) & (s2 < c.passed_s)
                corner = (c.wait_s, c.passed_s)
            ax.plot(*corner, marker, color=colour, ms=5, zorder=4)
        if mask.any():
            ax.contourf(s1, s2, mask.astype(float), levels=[0.5, 1.5], colors=[colour], alpha=0.3)
    draw_chart(result.chart, ax)
    s = result.trajectory.s
    draw_curve(s[:, 0], s[:, 1], ax, label="the chosen schedule", lw=2, color="tab:red", zorder=5)
    handles = [
        *ax.get_legend_handles_labels()[0],
        Patch(
            color="tab:orange",
            alpha=0.3,
            label="forbidden by robot 2's handshakes:\nrobot 2 past a wait point too early",
        ),
        Patch(
            color="tab:purple",
            alpha=0.3,
            label="forbidden by robot 1's handshakes:\nrobot 1 past a wait point too early",
        ),
        plt.Line2D([], [], color="tab:orange", marker="v", ls="", label="corner of a robot 2 handshake"),
        plt.Line2D([], [], color="tab:purple", marker="<", ls="", label="corner of a robot 1 handshake"),
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    ax.set_title(f"handshake staircases: {len(found)} handshakes, 8 pairs per chart obstacle\n({result.scenario.name})")
    save(fig, "handshakes.png")


def main() -> None:
    """Solve the bundled corridor and transit_a cells and draw every picture."""
    OUT.mkdir(parents=True, exist_ok=True)
    virtual_obstacle_point()
    point_cases()
    virtual_obstacle_line()
    corridor = coordchart.solve(coordchart.load_scenario(coordchart.bundled_scenario_path("corridor")))
    transit = coordchart.solve(coordchart.load_scenario(coordchart.bundled_scenario_path("transit_a")))
    virtual_obstacle_links(corridor.scenario, corridor.chart)
    chart_obstacles(corridor.chart)
    monotone_schedules(transit.scenario)
    chart_schedule(corridor, "chart_schedule.png")
    chart_schedule(transit, "baselines.png")
    joints(corridor)
    bounds([corridor, transit])
    timing_margin(corridor)
    handshakes(corridor)


if __name__ == "__main__":
    main()
