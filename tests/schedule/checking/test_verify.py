"""Independent verification (schedule.checking): it passes every returned schedule and catches broken ones."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from coordchart.chart import bundled_scenario_path
from coordchart.schedule import verify_trajectory
from coordchart.schedule.cli.main import main
from coordchart.schedule.io.files import CSV_COLUMNS, read_trajectory
from support.cells import FEASIBLE, INDEPENDENT_CHECK, scenario, solved

CHECK = INDEPENDENT_CHECK


@pytest.mark.slow
@pytest.mark.parametrize("name", FEASIBLE)
def test_solve_output_passes_the_independent_audit(tmp_path, name):
    assert main(["solve", str(bundled_scenario_path(name)), "--out", str(tmp_path), "--no-figures"]) == 0
    audit = subprocess.run(
        [sys.executable, str(CHECK), str(bundled_scenario_path(name)), str(tmp_path)], capture_output=True, text=True
    )
    assert audit.returncode == 0, audit.stdout
    summary = json.loads((tmp_path / "summary.json").read_text())
    header = (tmp_path / "trajectory.csv").read_text().splitlines()[0]
    assert header == CSV_COLUMNS
    assert {"duration", "lower_bound", "sequential", "baselines", "min_clearance"} <= set(summary)
    assert {"min_delay_robot1_first", "min_delay_robot2_first"} <= set(summary["baselines"])
    trajectory = read_trajectory(tmp_path / "trajectory.csv")
    assert trajectory.t[-1] == pytest.approx(summary["duration"], abs=1e-12)
    assert summary["min_clearance"] >= scenario(name).clearance
    assert summary["duration"] >= summary["lower_bound"]


def test_verification_catches_a_broken_trajectory():
    result = solved("transit_a")
    trajectory = result.trajectory
    faster = type(trajectory)(trajectory.t * 0.8, trajectory.s, trajectory.q, trajectory.qd / 0.8, trajectory.qdd)
    report = verify_trajectory(result.scenario, faster)
    assert not report.passed and any("limit" in f for f in report.failures)
    swapped = type(trajectory)(trajectory.t, trajectory.s[:, ::-1], trajectory.q, trajectory.qd, trajectory.qdd)
    assert not verify_trajectory(result.scenario, swapped).passed
