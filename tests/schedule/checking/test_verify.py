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
from coordchart.schedule.model.trajectory import sample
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
    assert trajectory.t[-1] == summary["duration"]
    last_time = (tmp_path / "trajectory.csv").read_text().splitlines()[-1].split(",")[0]
    assert last_time == repr(summary["duration"])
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


@pytest.mark.parametrize("dt", [0.001, 0.0007, 0.003, 0.01, 0.0123456789])
def test_sample_times_are_the_decimals_of_their_step(dt):
    result = solved("transit_b")
    trajectory, _ = sample(result.scenario, result.best.motion, dt)
    steps = len(trajectory.t) - 1
    assert trajectory.t.tolist() == [round(k * dt, 12) for k in range(steps + 1)]
    assert steps * dt == pytest.approx(trajectory.duration, abs=1e-12)
    assert trajectory.duration >= result.best.planned_duration
