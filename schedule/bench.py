"""``make bench``: durations, bounds and solve times on the bundled scenario suite (median of several runs).

Speed is measured here, never asserted in tests.
"""

from __future__ import annotations

import argparse
import io
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..chart.scenario import Scenario, bundled_scenario_path, bundled_scenarios, load_scenario
from ..chart.types import FloatArray
from .best_known import BEST_KNOWN
from .execution.handshakes import handshakes
from .execution.plan import handshake_plan
from .execution.practice import practice
from .execution.replay import Faults, replay
from .io.files import drop_prepared_figures, prepare_figures, readied_ticks
from .pipeline import EFFORTS
from .pipeline.solve import solve
from .report.drawing import draw_all
from .report.result import CHART_LAYOUT, JOINTS_LAYOUT, Result


def execution_row(result: Result) -> str:
    """One ``make bench`` row: the plan, its timing margin, and its cycle times replayed with handshakes, as the
    handshake plan (:func:`handshake_plan`) and as practice.

    Each runs on time and with either arm 100 ms late; practice is :func:`practice`. Every cycle time is
    followed by its cost over the minimum-time plan, ms; the handshake plan's on-time run also by its cost
    over the handshake plan itself and its waits.
    """
    faults = Faults(np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.1]]), np.ones((3, 2)), np.zeros((3, 2, 0, 2)))
    motion = result.best.motion
    conditions = handshakes(result.chart, motion)
    guarded = replay(result.scenario, motion, faults, conditions).cycle_time
    ready = handshake_plan(result.scenario, result.chart, motion)
    planned = replay(result.scenario, ready.motion, faults, ready.conditions)
    own, rule = practice(result.scenario, result.chart)
    baseline = replay(result.scenario, own, faults, rule).cycle_time

    def cells(values: FloatArray) -> str:
        return " | ".join(f"{v:.4f} ({1000 * (v - motion.duration):+.0f})" for v in values)

    itself = f"{1000 * (planned.cycle_time[0] - ready.motion.duration):+.0f} ms, {planned.waits[0].sum():.3f} s"
    return (
        f"| {result.scenario.name} | {motion.duration:.4f} | {1000 * result.timing_margin:.4f} | {len(conditions)} "
        f"| {cells(guarded)} | {ready.motion.duration:.4f} | {itself} | {cells(planned.cycle_time)} "
        f"| {cells(baseline)} |"
    )


#: The bundled scenarios that have a schedule (``deadlock`` has none by design).
FEASIBLE = tuple(name for name in bundled_scenarios() if name != "deadlock")
STAGES = ("chart", "time laws", "bound", "baselines", "search", "nlp", "verification")
#: The jerk-limited cells: every bundled cell with the default limits (``--smooth``), and a scenario file with
#: ``jerk_limit`` (transit_a with limits on every joint).
JERK_CELLS = (
    *((bundled_scenario_path(name), True) for name in FEASIBLE),
    (Path(__file__).resolve().parents[1] / "examples" / "transit_a_jerk.toml", False),
)


def _row(name: str, runs: int) -> str:
    scenario = load_scenario(bundled_scenario_path(name))
    results, walls, cpus = [], [], []
    for _ in range(runs):
        wall, cpu = time.perf_counter(), time.process_time()
        results.append(solve(scenario))
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    result = results[0]
    best = BEST_KNOWN[name][0]
    stages = " ".join(f"{statistics.median(r.stages.get(s, 0.0) for r in results):5.2f}" for s in STAGES)
    t1, t2 = result.robot_durations
    return (
        f"| {name} | {t1:.4f} | {t2:.4f} | {result.chart_lower_bound:.4f} | {result.duration:.4f} | {best:.4f} "
        f"| {100 * result.optimality_gap:.2f} | {1000 * (result.duration - best):+.1f} | {result.method} "
        f"| {statistics.median(walls):.2f} | {statistics.median(cpus):.2f} | {stages} |"
    )


def main(argv: list[str] | None = None) -> None:
    """Print the benchmark table (Markdown)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args(argv)
    print(f"durations in s at dt = 1 ms; solve times are the median of {args.runs} runs")
    print(
        "| scenario | T1* | T2* | chart bound | duration | best known | gap % | vs best (ms) | method "
        f"| wall s | cpu s | {' '.join(s[:5] for s in STAGES)} |"
    )
    print("|---" * 12 + "|")
    for name in FEASIBLE:
        print(_row(name, args.runs), flush=True)
    print(
        "gap %: duration / chart bound - 1, at most what any schedule could gain; vs best: the duration minus "
        "the best known verified schedule (BEST_KNOWN.md), in ms; stage columns: wall seconds per stage"
    )
    _nlp_table()
    _effort_table()
    _execution_table()
    _jerk_table(args.runs)
    _start_up(args.runs)
    _command_table(args.runs)
    _cell_table()


def _process_wall(argv: list[str], runs: int) -> float:
    """Median wall time of ``coordchart ARGV`` as a new process, s (one warm-up run first, not counted)."""
    walls = []
    for _ in range(runs + 1):
        wall = time.perf_counter()
        subprocess.run([sys.executable, "-m", "coordchart", *argv], check=True, capture_output=True)
        walls.append(time.perf_counter() - wall)
    return statistics.median(walls[1:])


def _start_up(runs: int) -> None:
    """Start-up: the whole ``check`` process, and ``solve --no-figures`` above the solve itself (default scenario)."""
    from ..chart.scenario import default_scenario_path

    scenario = load_scenario(default_scenario_path())
    solves = []
    for _ in range(runs):
        wall = time.perf_counter()
        solve(scenario)
        solves.append(time.perf_counter() - wall)
    inside = statistics.median(solves)
    with tempfile.TemporaryDirectory() as out:
        check = _process_wall(["check"], runs)
        whole = _process_wall(["solve", "--no-figures", "--out", str(Path(out))], runs)
    print()
    print(f"start-up on {scenario.name}, wall s, median of {runs} runs as new processes (targets: 0.3 and 0.6)")
    print("| check | solve --no-figures | solve() in process | solve --no-figures above the solve |")
    print("|---" * 4 + "|")
    print(f"| {check:.3f} | {whole:.3f} | {inside:.3f} | {whole - inside:.3f} |")


def _jerk_table(runs: int) -> None:
    """Every cell without and with a jerk limit, against each arm's own jerk-limited optimum (times: median of
    ``runs`` solves, whose results are the same)."""
    print()
    print(
        "jerk-limited schedules at 1 ms (bundled cells with --smooth, and the example with its jerk_limit): "
        f"T* and T^J each arm alone without and with the jerk limit; times the median of {runs} runs"
    )
    print(
        "| scenario | T1* | T2* | T1^J | T2^J | best jerk baseline s | without s | jerk-limited s | by | extra ms "
        "| 1.5 x arm extra ms | jerk stage s | solve wall s |"
    )
    print("|---" * 13 + "|")
    for path, smooth in JERK_CELLS:
        walls, stages = [], []
        for _ in range(runs):
            wall = time.perf_counter()
            result = solve(load_scenario(path), smooth=smooth)
            walls.append(time.perf_counter() - wall)
            stages.append(result.stages["jerk"])
        jerk = result.jerk
        assert jerk is not None
        own, alone = jerk.robot_durations, result.robot_durations
        baselines = [t for t in jerk.baselines.values() if t is not None]
        arm_extra = max(own[k] - alone[k] for k in range(2))
        print(
            f"| {Path(path).stem} | {alone[0]:.4f} | {alone[1]:.4f} | {own[0]:.4f} | {own[1]:.4f} "
            f"| {min(baselines, default=float('nan')):.4f} | {jerk.unlimited.duration:.4f} "
            f"| {jerk.candidate.duration:.4f} | {jerk.candidate.provenance.steps[0].method} "
            f"| {1000 * jerk.extra_time:+.1f} | {1500 * arm_extra:.1f} | {statistics.median(stages):.2f} "
            f"| {statistics.median(walls):.2f} |",
            flush=True,
        )
    print(
        "T^J: each arm alone on its own jerk-limited time-optimal law (converged to 0.1 %); best jerk baseline: "
        "minimum delay or sequential with each arm on that law; by: the first step of how the jerk-limited "
        "schedule was made; arm extra: max_k T_k^J - T_k*"
    )


def _cell_table() -> None:
    """The bundled cells of more than two arms: duration, best baseline, interlock, bound, gap, wall and CPU time,
    and the handshakes with the cycle time they give on time."""
    from ..chart.cell import bundled_cell_path, bundled_cells, load_cell
    from ..errors import NoCoordinationError
    from .execution.replay import Faults, replay
    from .pipeline.cell import solve_cell

    print()
    print("cells of more than two arms (start times, then one law per arm where it gains), s at 1 ms, one run each")
    print(
        "| cell | arms | interacting pairs | duration | by | best baseline | interlock | chart bound | gap % | wall s "
        "| cpu s | handshakes | on time with them |"
    )
    print("|---" * 13 + "|")
    for name in bundled_cells():
        cell = load_cell(bundled_cell_path(name))
        wall, cpu = time.perf_counter(), time.process_time()
        try:
            plan = solve_cell(cell)
        except NoCoordinationError as error:
            print(f"| {name} | {cell.size} | - | no schedule: {error} |" + " |" * 9, flush=True)
            continue
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        found = [(value, key) for key, (value, _) in plan.baselines.items() if value is not None]
        best = f"{min(found)[0]:.4f} ({min(found)[1]})" if found else "-"
        interlock = plan.baselines["interlock"][0]
        held = replay(cell, plan.motion, Faults.none(arms=cell.size), plan.handshakes, pairs=sorted(plan.charts))
        print(
            f"| {name} | {cell.size} | {len(plan.charts)} | {plan.duration:.4f} | {plan.provenance.method} | {best} "
            f"| {'none' if interlock is None else f'{interlock:.4f}'} | {plan.chart_lower_bound:.4f} "
            f"| {100 * plan.optimality_gap:.2f} | {wall:.2f} | {cpu:.2f} | {len(plan.handshakes)} "
            f"| {held.cycle_time[0]:.4f} |",
            flush=True,
        )


def _nlp_table() -> None:
    """Both NLP formulations side by side, run on every scenario (``nlp="always"``), against minimum delay."""
    print()
    print('the two NLPs with nlp="always": best verified duration (s), IPOPT iterations and seconds (all solves)')
    print("| scenario | min delay | path-rate | iterations | s | time-domain | iterations | s | bound | gap closed % |")
    print("|---" * 10 + "|")
    for name in FEASIBLE:
        print(_nlp_row(solve(load_scenario(bundled_scenario_path(name)), nlp="always")), flush=True)
    print(
        "gap closed: the share of the gap between minimum delay and the chart bound that the fastest schedule "
        "closes (0 where minimum delay stays fastest; - where it collides)"
    )


def _effort_table() -> None:
    """Each planning effort per cell: planned duration (unrounded), solve CPU, and the planned gap to the best known."""
    print()
    print(
        "each planning effort: planned duration (s, before the 1 ms grid), solve cpu s, planned minus best known (ms)"
    )
    print("| scenario | default | cpu s | vs best | max | cpu s | vs best | best known |")
    print("|---" * 8 + "|")
    for name in FEASIBLE:
        scenario, best = load_scenario(bundled_scenario_path(name)), BEST_KNOWN[name][0]
        cells = [name]
        for effort in EFFORTS:
            cpu = time.process_time()
            planned = solve(scenario, effort=effort).best.planned_duration
            cells += [f"{planned:.5f}", f"{time.process_time() - cpu:.2f}", f"{1000 * (planned - best):+.2f}"]
        print("| " + " | ".join([*cells, f"{best:.4f}"]) + " |", flush=True)
    print("max: the time-domain NLP's schedule refined once more on a finer mesh, where the NLP runs")


def _nlp_row(result: Result) -> str:
    def fastest(method: str) -> float | None:
        return min((c.duration for c in result.candidates if c.method.startswith(method)), default=None)

    def shown(value: float | None) -> str:
        return "-" if value is None else f"{value:.4f}"

    cells = [result.scenario.name, shown(fastest("min_delay"))]
    for method, formulation in (("path-rate NLP", "path-rate"), ("time-domain NLP", "time-domain")):
        solves = [s for s in result.nlp if s.formulation == formulation]
        seconds = sum(s.seconds for s in solves)
        cells += [shown(fastest(method)), str(sum(s.iterations for s in solves)), f"{seconds:.2f}"]
    delay = fastest("min_delay")
    closed = (
        "-" if delay is None else f"{100 * max(delay - result.duration, 0.0) / (delay - result.chart_lower_bound):.0f}"
    )
    return "| " + " | ".join([*cells, f"{result.chart_lower_bound:.4f}", closed]) + " |"


def _execution_table() -> None:
    """Cycle times replayed with handshakes against the interlock baseline: on time and with one arm 100 ms late."""

    print()
    print(
        "cycle times in s replayed at 1 ms, each with its cost over the minimum-time plan in ms: the chosen schedule "
        "with handshakes, the handshake plan with its handshakes, and practice (interlock)"
    )
    print(
        "| scenario | plan | timing margin ms | handshakes | on time | robot1 +0.1 s | robot2 +0.1 s "
        "| handshake plan | its cost and waits on time | on time | robot1 +0.1 s | robot2 +0.1 s "
        "| interlock on time | interlock robot1 +0.1 s | interlock robot2 +0.1 s |"
    )
    print("|---" * 15 + "|")
    for name in FEASIBLE:
        print(execution_row(solve(load_scenario(bundled_scenario_path(name)))), flush=True)
    print(
        "handshakes: 8 pairs per chart obstacle; interlock: each arm on its own optimal law, the waiting arm stops at "
        "its zone until the other has left (the faster order). On time the handshake schedule costs the braking "
        "its follower needs wherever the plan passes an obstacle closer than its stopping distance: no position "
        "handshake can be free there (tests/schedule/execution/test_execution.py shows such an instant in every "
        "scenario). The handshake plan has that braking planned in: on time it never waits."
    )


def _command_table(runs: int) -> None:
    """The whole ``coordchart solve`` per cell as a new process, with its default figures and without."""
    print()
    print(f"coordchart solve per cell as a new process, wall s, median of {runs} runs (target: 1.0 with figures)")
    print(
        "| scenario | with figures | --no-figures | figures' cost in the command | figures in process, one after "
        "the other | figures as the worker draws them (two at once) | solve() cpu in process (median) |"
    )
    print("|---" * 7 + "|")
    for name in FEASIBLE:
        path = str(bundled_scenario_path(name))
        with tempfile.TemporaryDirectory() as out:
            figures = _process_wall(["solve", path, "--out", out, "--quiet"], runs)
            plain = _process_wall(["solve", path, "--out", out, "--quiet", "--no-figures"], runs)
        scenario = load_scenario(path)
        cpu = statistics.median(_solve_cpu(scenario) for _ in range(runs))
        result = solve(scenario)
        drawn = statistics.median(_figure_seconds(result) for _ in range(runs))
        together = statistics.median(_figure_seconds(result, draw_all) for _ in range(runs))
        print(
            f"| {name} | {figures:.2f} | {plain:.2f} | {figures - plain:+.2f} | {drawn:.2f} | {together:.2f} "
            f"| {cpu:.2f} |",
            flush=True,
        )


def _solve_cpu(scenario: Scenario) -> float:
    """CPU seconds of one ``solve(scenario)`` in this process."""
    cpu = time.process_time()
    solve(scenario)
    return time.process_time() - cpu


def _figure_seconds(result: Result, draw: Callable[[Result, bool], object] | None = None) -> float:
    """Wall time of drawing and encoding the command's two default figures of a result, s: one after the other
    here, or by ``draw`` (the worker's :func:`~coordchart.schedule.report.drawing.draw_all`) from figures made
    beforehand with their ticks, as the worker makes them while it waits for the result."""
    if draw is None:
        wall = time.perf_counter()
        for _, write in result.figures("."):
            write(io.BytesIO())
        return time.perf_counter() - wall
    prepare_figures([JOINTS_LAYOUT, CHART_LAYOUT])
    for _ in readied_ticks():
        pass
    wall = time.perf_counter()
    draw(result, False)
    wall = time.perf_counter() - wall
    # The figure the forked copy took is still here: the next drawing must make its own, as the command does.
    drop_prepared_figures()
    return wall


if __name__ == "__main__":
    main()
