"""Solve every bundled scenario with a progress bar; one summary line each, deadlocks reported."""

import sys
import time
from pathlib import Path

from coordchart.chart import NoCoordinationError, bundled_scenario_path, bundled_scenarios, load_scenario
from coordchart.schedule import solve

OUT = Path("out/examples/batch")


def progress(done: int, total: int, label: str) -> None:
    """A one-line text progress bar on stderr."""
    filled = int(30 * done / total)
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (30 - filled)}] {done}/{total} {label:<12}")
    sys.stderr.flush()


def main() -> None:
    """Solve all bundled scenarios."""
    names = bundled_scenarios()
    lines = []
    for k, name in enumerate(names):
        progress(k, len(names), name)
        started = time.perf_counter()
        try:
            result = solve(load_scenario(bundled_scenario_path(name)))
            result.write(OUT / name)
            lines.append(
                f"{name:<10} {result.duration:7.4f} s  chart lower bound {result.chart_lower_bound:7.4f} s  "
                f"{result.method}"
            )
        except NoCoordinationError as error:
            lines.append(f"{name:<10} no coordination: {error}")
        lines[-1] += f"  ({time.perf_counter() - started:.2f} s)"
    progress(len(names), len(names), "done")
    sys.stderr.write("\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
