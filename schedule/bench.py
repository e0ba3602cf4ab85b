"""``make bench``: durations and stage times on the bundled scenario suite (median of several runs).

Speed is measured here, never asserted in tests.
"""

from __future__ import annotations

import argparse
import statistics
import time

from chart.scenario import bundled_scenario_path, bundled_scenarios, load_scenario
from schedule.solve import solve

STAGES = ("chart", "search", "nlp", "toppra", "baselines", "verification")


def _fmt(value: float | None) -> str:
    return "   -  " if value is None else f"{value:6.3f}"


def main(argv: list[str] | None = None) -> None:
    """Print the benchmark table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args(argv)
    print(f"durations in s; stage times in s, median of {args.runs} runs")
    print(
        f"{'scenario':<10} {'bound':>6} {'cbound':>6} {'seq':>6} {'mdelay':>6} {'ilock':>6} {'coord':>6} {'gap%':>5} | "
        + " ".join(f"{s[:6]:>6}" for s in STAGES)
        + f" {'total':>6}  method"
    )
    for name in bundled_scenarios():
        if name == "deadlock":
            continue
        scenario = load_scenario(bundled_scenario_path(name))
        runs, totals = [], []
        for _ in range(args.runs):
            started = time.perf_counter()
            runs.append(solve(scenario))
            totals.append(time.perf_counter() - started)
        result = runs[0]
        baselines = result.baselines
        delays = [d for d in (baselines["min_delay_robot1_first"], baselines["min_delay_robot2_first"]) if d]
        interlocks = [d for d in (baselines["interlock_robot1_first"], baselines["interlock_robot2_first"]) if d]
        verified = [d for d in baselines.values() if d is not None]
        gap = None
        if verified and min(verified) > result.chart_bound:
            gap = 100.0 * (min(verified) - result.duration) / (min(verified) - result.chart_bound)
        stages = [statistics.median(r.stages.get(s, 0.0) for r in runs) for s in STAGES]
        print(
            f"{name:<10} {_fmt(result.lower_bound)} {_fmt(result.chart_bound)} {_fmt(result.sequential)} "
            f"{_fmt(min(delays) if delays else None)} "
            f"{_fmt(min(interlocks) if interlocks else None)} {_fmt(result.duration)} "
            f"{'  -  ' if gap is None else f'{gap:5.1f}'} | "
            + " ".join(f"{v:6.3f}" for v in stages)
            + f" {statistics.median(totals):6.3f}  {result.method}"
        )
    print(
        "bound: max(T1*, T2*); cbound: the chart lower bound (no schedule can be faster); gap%: share of the gap "
        "between the best verified baseline and cbound closed by coordchart"
    )


if __name__ == "__main__":
    main()
