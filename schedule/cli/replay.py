"""``coordchart replay``: a solved schedule run under the faults named on the command line."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...chart.scenario import Scenario, load_scenario
from ..execution.handshakes import handshakes
from ..execution.replay import Fault, Faults, replay


def command_faults(delays: list[Fault], pauses: list[Fault], slows: list[Fault]) -> Faults:
    """One run of the parsed ``--delay``, ``--pause`` and ``--slow`` faults (``schedule.cli.parse_fault``); repeats of
    ``--delay`` or ``--slow`` for one arm add up and multiply, each ``--pause`` is one more pause."""
    faults = Faults.none()
    for arm, (delay,) in delays:
        faults.delay[0, arm] += delay
    for arm, (share,) in slows:
        faults.share[0, arm] *= share
    per_arm = [[numbers for a, numbers in pauses if a == arm] for arm in (0, 1)]
    table = np.zeros((1, 2, max(len(p) for p in per_arm), 2))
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


def replay_command(
    scenario: Scenario | str | Path,
    out: Path,
    faults: Faults,
    described: str,
    with_handshakes: bool,
    plan_for_handshakes: bool = False,
) -> tuple[str, list[Path]]:
    """``coordchart replay``: solve, replay under the faults, write the replayed ``trajectory.csv``.

    With ``plan_for_handshakes`` the schedule replayed is the handshake plan (:func:`handshake_plan`).

    Returns
    -------
    message, written
        One line with the clearance and the cycle time, and the files written.
    """
    from ..io.files import commit_all, trajectory_writer
    from ..pipeline.solve import solve

    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    result = solve(scenario, handshake_plan=plan_for_handshakes)
    conditions = handshakes(result.chart, result.best.motion) if with_handshakes else None
    run = replay(scenario, result.best.motion, faults, conditions)
    written = commit_all([(out / "trajectory.csv", trajectory_writer(run.trajectory(scenario)))])
    mode = f"with {len(conditions)} handshakes" if conditions is not None else "timed"
    safe = "clear" if run.min_clearance[0] >= scenario.clearance else "COLLIDES"
    message = (
        f"{scenario.name}: {result.method} replayed {mode}, {described}: cycle time {run.cycle_time[0]:.4f} s "
        f"(plan {result.duration:.4f} s), min clearance {run.min_clearance[0]:.4g} "
        f"(required {scenario.clearance:g}, {safe}), waits {run.waits[0, 0]:.3f} s / {run.waits[0, 1]:.3f} s"
    )
    return message, written
