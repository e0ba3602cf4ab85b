"""``make bench``: durations, bounds and solve times on the bundled scenario suite (median of several runs).

Speed is measured here, never asserted in tests.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from chart.scenario import bundled_scenario_path, bundled_scenarios, load_scenario
from schedule.best_known import BEST_KNOWN
from schedule.solve import solve

STAGES = ("chart", "time laws", "baselines", "search", "nlp", "verification")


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
        f"| {name} | {t1:.4f} | {t2:.4f} | {result.chart_bound:.4f} | {result.duration:.4f} | {best:.4f} "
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
    for name in bundled_scenarios():
        if name != "deadlock":
            print(_row(name, args.runs), flush=True)
    print(
        "gap %: duration / chart bound - 1, at most what any schedule could gain; vs best: the duration minus "
        "the best known verified schedule (BEST_KNOWN.md), in ms; stage columns: wall seconds per stage"
    )
    _execution_table()
    _start_up(args.runs)


def _process_wall(argv: list[str], runs: int) -> float:
    """Median wall time of ``coordchart ARGV`` as a new process, s (one warm-up run first, not counted)."""
    walls = []
    for _ in range(runs + 1):
        wall = time.perf_counter()
        subprocess.run([sys.executable, "-m", "schedule.cli", *argv], check=True, capture_output=True)
        walls.append(time.perf_counter() - wall)
    return statistics.median(walls[1:])


def _start_up(runs: int) -> None:
    """Start-up: the whole ``check`` process, and ``solve --no-figures`` above the solve itself (default scenario)."""
    from chart.scenario import default_scenario_path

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


def _execution_table() -> None:
    """Cycle times replayed with handshakes against the interlock baseline: on time and with one arm 100 ms late."""
    from schedule.execution import execution_row

    print()
    print("cycle times in s replayed at 1 ms: the chosen schedule with handshakes, and practice (interlock)")
    print(
        "| scenario | plan | timing margin ms | handshakes | on time | robot1 +0.1 s | robot2 +0.1 s "
        "| interlock on time | interlock robot1 +0.1 s | interlock robot2 +0.1 s |"
    )
    print("|---" * 10 + "|")
    for name in bundled_scenarios():
        if name != "deadlock":
            print(execution_row(solve(load_scenario(bundled_scenario_path(name)))), flush=True)
    print(
        "handshakes: 8 pairs per chart obstacle; interlock: each arm on its own optimal law, the waiting arm stops at "
        "its zone until the other has left (the faster order)"
    )


if __name__ == "__main__":
    main()
