"""Solve a scenario file (default: the bundled swap_c) exactly as `coordchart solve` does."""

import sys

from coordchart.chart import bundled_scenario_path
from coordchart.schedule.cli.main import main

if __name__ == "__main__":
    scenario = sys.argv[1] if len(sys.argv) > 1 else str(bundled_scenario_path("swap_c"))
    sys.exit(main(["solve", scenario, "--out", "out/examples/solve_file"]))
