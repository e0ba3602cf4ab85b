"""``coordchart replay``: a solved schedule run under the faults named on the command line."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ...chart.cell import Cell
from ...chart.scenario import Scenario, load_scenario
from ...errors import ScenarioError
from ..execution.handshakes import handshakes
from ..execution.replay import DONE, REPLAY_STEP, Fault, Faults, Replay, replay
from ..model.motion import Motion
from ..model.sampling import MAX_ROWS


def command_faults(delays: list[Fault], pauses: list[Fault], slows: list[Fault], arms: int = 2) -> Faults:
    """One run of the parsed ``--delay``, ``--pause`` and ``--slow`` faults (``schedule.cli.parse_fault``) of
    ``arms`` arms; repeats of ``--delay`` or ``--slow`` for one arm add up and multiply, each ``--pause`` is one
    more pause."""
    faults = Faults.none(arms=arms)
    for arm, (delay,) in delays:
        faults.delay[0, arm] += delay
    for arm, (share,) in slows:
        faults.share[0, arm] *= share
    per_arm = [[numbers for a, numbers in pauses if a == arm] for arm in range(arms)]
    table = np.zeros((1, arms, max(len(p) for p in per_arm), 2))
    for arm, listed in enumerate(per_arm):
        if listed:
            table[0, arm, : len(listed)] = listed
    return Faults(faults.delay, faults.share, table)


def describe_faults(delays: list[Fault], pauses: list[Fault], slows: list[Fault]) -> str:
    """The faults in words, for the command's one line (``on time`` when there are none)."""
    words = [f"robot{arm + 1} {d:g} s late" for arm, (d,) in delays]
    words += [f"robot{arm + 1} paused {length:g} s at {at:g} s" for arm, (at, length) in pauses]
    words += [f"robot{arm + 1} at {100 * share:g} % speed" for arm, (share,) in slows]
    return ", ".join(words) or "on time"


def check_fault_size(faults: Faults, plan_duration: float = 0.0) -> None:
    """Refuse faults whose replay would exceed the export's row cap at :data:`REPLAY_STEP` (what ``solve`` refuses).

    The replay lasts at most the plan plus the late starts and pauses, at the slowest arm's share of speed;
    before the plan is known it counts as one step long.

    Raises
    ------
    ScenarioError
        One sentence naming the faults' length and the cap.
    """
    added = float(faults.delay[0].max() + faults.pauses[0, ..., 1].sum(axis=-1).max())
    horizon = (max(plan_duration, REPLAY_STEP) + added) / float(faults.share[0].min())
    if not horizon <= MAX_ROWS * REPLAY_STEP:
        raise ScenarioError(
            f"the faults would make the replay last up to {horizon:.6g} s, more than the {MAX_ROWS} rows of "
            f"{REPLAY_STEP:g} s a replay may take: choose shorter delays and pauses or a larger --slow share"
        )


def replay_command(
    scenario: Scenario | str | Path,
    out: Path,
    faults: Faults,
    described: str,
    with_handshakes: bool,
    plan_for_handshakes: bool = False,
    progress: Callable[[str], None] | None = None,
) -> tuple[str, list[Path], bool]:
    """``coordchart replay``: solve, replay under the faults, write the replayed ``trajectory.csv`` and summary.

    With ``plan_for_handshakes`` the schedule replayed is the handshake plan (:func:`handshake_plan`);
    ``progress`` is told each stage (:func:`~coordchart.schedule.pipeline.solve.solve`), then ``"replay"``.

    Returns
    -------
    message, written, collided
        One line with the clearance and the cycle time, the files written, and whether the run collided.

    Raises
    ------
    ScenarioError
        The faults would make the replay exceed the row cap (:func:`check_fault_size`).
    """
    from ..pipeline.solve import solve

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    check_fault_size(faults)
    result = solve(scenario, handshake_plan=plan_for_handshakes, progress=progress)
    check_fault_size(faults, result.best.motion.duration)
    if progress is not None:
        progress("replay")
    conditions = handshakes(result.chart, result.best.motion) if with_handshakes else None
    run = replay(scenario, result.best.motion, faults, conditions)
    summary = replay_summary(scenario, result.best.motion, run, faults, described, conditions)
    summary["method"] = result.method
    return _committed(scenario, out, run, described, summary)


def cell_replay_command(
    cell: Cell, out: Path, faults: Faults, described: str, with_handshakes: bool
) -> tuple[str, list[Path], bool]:
    """``coordchart replay`` of a cell of more than two arms: solve it, replay its schedule under the faults
    (with :attr:`~coordchart.schedule.report.cell.CellPlan.handshakes` if asked), write the replayed
    ``trajectory.csv`` and summary; returns as :func:`replay_command` does."""
    from ..pipeline.cell import solve_cell

    check_fault_size(faults)
    plan = solve_cell(cell)
    check_fault_size(faults, plan.motion.duration)
    conditions = plan.handshakes if with_handshakes else None
    run = replay(cell, plan.motion, faults, conditions, pairs=sorted(plan.charts))
    summary = replay_summary(cell, plan.motion, run, faults, described, conditions)
    summary["method"] = plan.provenance.method
    return _committed(cell, out, run, described, summary)


def _committed(
    scenario: Scenario | Cell, out: Path, run: Replay, described: str, summary: dict[str, Any]
) -> tuple[str, list[Path], bool]:
    """Write the replayed ``trajectory.csv`` and the summary in one commit; the command's line, the files written
    and whether the run collided."""
    from ..io.files import commit_all, json_writer, trajectory_writer

    written = commit_all(
        [
            (out / "trajectory.csv", trajectory_writer(run.trajectory(scenario))),
            (out / "summary.json", json_writer(summary)),
        ]
    )
    return _message(scenario.name, described, summary), written, summary["collided"]


def _message(name: str, described: str, summary: dict[str, Any]) -> str:
    """The command's one line: the cycle time, the clearance, and where each arm's time went."""
    count = summary["handshakes"]
    mode = f"with {count} handshakes" if count is not None else "timed"
    return (
        f"{name}: {summary['method']} replayed {mode}, {described}: cycle time {summary['cycle_time']:.4f} s "
        f"(plan {summary['plan_duration']:.4f} s), min clearance {summary['min_clearance']:.4g} "
        f"(required {summary['clearance']:g}, {'COLLIDES' if summary['collided'] else 'clear'}); "
        + "; ".join(
            f"robot{k + 1} arrives {1000 * arm['late']:+.1f} ms late: waits {1000 * arm['waits']:.1f} ms, "
            f"slowed {1000 * arm['slowed']:.1f} ms"
            for k, arm in enumerate(summary["robots"])
        )
    )


def replay_summary(
    scenario: Scenario | Cell, motion: Motion, run: Replay, faults: Faults, described: str, conditions: list | None
) -> dict[str, Any]:
    """The replay's ``summary.json``: cycle time, clearance, whether it collided, and where each arm's time went.

    Each arm arrives ``late`` after its planned arrival: its late start, its
    pauses, its ``waits`` (standing still at handshakes), and the rest,
    ``slowed`` (running below its planned speed: a ``--slow`` share, or braking
    toward a handshake's wait point).
    """
    arms = range(len(scenario.robots))
    planned = [_arrival(motion.progress, arm, motion.duration) for arm in arms]
    arrived = [_first_at_goal(run.t, run.s[:, 0, arm]) for arm in arms]
    robots = []
    for arm in arms:
        late = arrived[arm] - planned[arm]
        delay, paused, waits = (
            float(faults.delay[0, arm]),
            float(faults.pauses[0, arm, :, 1].sum()),
            float(run.waits[0, arm]),
        )
        robots.append(
            {
                "planned_arrival": planned[arm],
                "arrival": arrived[arm],
                "late": late,
                "late_start": delay,
                "paused": paused,
                "waits": waits,
                "stops": int(run.stops[0, arm]),
                "slowed": late - delay - paused - waits,
            }
        )
    return {
        "cycle_time": float(run.cycle_time[0]),
        "plan_duration": motion.duration,
        "faults": described,
        "handshakes": None if conditions is None else len(conditions),
        "min_clearance": float(run.min_clearance[0]),
        "clearance": scenario.clearance,
        "collided": bool(run.min_clearance[0] < scenario.clearance),
        "robots": robots,
    }


def _arrival(progress, arm: int, duration: float) -> float:
    """When arm ``arm`` of a plan reaches ``s = 1``, s (its law may end before the plan's duration)."""
    t = np.linspace(0.0, duration, max(int(np.ceil(duration / REPLAY_STEP)), 1) + 1)
    return _first_at_goal(t, progress(t)[0][:, arm])


def _first_at_goal(t: np.ndarray, s: np.ndarray) -> float:
    """The first of the times ``t`` (shape (n,)) at which the non-decreasing ``s`` is within :data:`DONE` of 1, s."""
    return float(t[min(int(np.searchsorted(s, 1.0 - DONE)), len(t) - 1)])
