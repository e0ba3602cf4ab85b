"""Jerk-limited plans (issue 10): the limit kept by third differences, the cost reported, ``--smooth``, refusals."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from coordchart.chart import bundled_scenario_path, load_scenario
from coordchart.schedule import solve
from coordchart.schedule.checking.verify import POSITION_ROUNDING
from coordchart.schedule.cli.main import main
from coordchart.schedule.io.files import read_trajectory
from coordchart.schedule.planning.jerk.plan import _smoothed
from coordchart.schedule.planning.jerk.segment import RAMP_TIME, scenario_limits
from support.cells import ROOT
from support.independent_check import audit

EXAMPLE = ROOT / "examples" / "transit_a_jerk.toml"


@pytest.fixture(scope="module")
def jerk_run(tmp_path_factory) -> Path:
    """``coordchart solve`` of the example with a jerk limit on every joint."""
    out = tmp_path_factory.mktemp("jerk")
    assert main(["solve", str(EXAMPLE), "--out", str(out), "--no-figures"]) == 0
    return out


@pytest.mark.slow
def test_the_exported_motion_keeps_the_jerk_limit_by_third_differences(jerk_run):
    spec = tomllib.loads(EXAMPLE.read_text())
    limit = np.array(spec["robot1"]["jerk_limit"] + spec["robot2"]["jerk_limit"])
    trajectory = read_trajectory(jerk_run / "trajectory.csv")
    dt = trajectory.dt
    ratio = np.max(np.abs(np.diff(trajectory.q, 3, axis=0)) / dt**3 / limit)
    # Within the limit up to the positions' rounding, and close to it: the limit shapes the motion.
    assert 0.9 < ratio <= 1.0 + 8.0 * POSITION_ROUNDING / dt**3 / limit.min()
    # Velocity, acceleration, clearance and jerk, audited by the independent checker.
    assert audit(EXAMPLE, jerk_run) == []


@pytest.mark.slow
def test_the_cost_of_the_jerk_limit_is_reported_against_the_plan_without_it(jerk_run):
    summary = json.loads((jerk_run / "summary.json").read_text())
    jerk = summary["jerk"]
    assert jerk["source"] == "scenario"
    assert summary["duration"] == jerk["duration"]
    assert jerk["unlimited_duration"] == min(summary["candidates"].values())
    assert jerk["extra_time"] >= 0.0
    assert jerk["extra_time"] == pytest.approx(jerk["duration"] - jerk["unlimited_duration"], abs=2e-9)
    assert jerk["third_difference_ratio"] <= 1.0 and jerk["motion_ratios"]["jerk"] <= 1.0


@pytest.mark.slow
def test_every_searched_route_is_smoothed_where_a_jerk_limit_applies():
    """Minimum delay is the fastest unsmoothed schedule, but here a slower searched route smooths into a faster
    jerk-limited one than any other candidate does (measured 1.423 s, against 1.602 s without the routes); the
    jerk-limited minimum delay, each arm on its own jerk-limited law, is faster still (1.165 s)."""
    result = solve(load_scenario(EXAMPLE))
    limits = scenario_limits(result.scenario)
    others = tuple(c for c in result.candidates if c.method != "search")
    assert len(others) < len(result.candidates)
    with_routes, _ = _smoothed(result.scenario, result.candidates, limits, result.dt)
    without, _ = _smoothed(result.scenario, others, limits, result.dt)
    assert with_routes is not None and without is not None
    assert with_routes.candidate.duration < without.candidate.duration
    assert with_routes.candidate.provenance.steps[0].method == "search"
    assert result.duration <= with_routes.candidate.duration


@pytest.mark.slow
def test_smooth_adds_a_jerk_limited_csv_and_leaves_the_raw_plan_byte_identical(tmp_path):
    scenario = bundled_scenario_path("transit_a")
    raw, smooth = tmp_path / "raw", tmp_path / "smooth"
    assert main(["solve", str(scenario), "--out", str(raw), "--no-figures"]) == 0
    assert main(["solve", str(scenario), "--out", str(smooth), "--no-figures", "--smooth"]) == 0
    assert (raw / "trajectory.csv").read_bytes() == (smooth / "trajectory.csv").read_bytes()
    assert "jerk" not in json.loads((raw / "summary.json").read_text())
    assert not (raw / "trajectory_smooth.csv").exists()
    jerk = json.loads((smooth / "summary.json").read_text())["jerk"]
    # Without a jerk_limit: each joint's acceleration limit over the ramp time.
    spec = tomllib.loads(scenario.read_text())
    for robot in ("robot1", "robot2"):
        assert jerk["limit"][robot] == pytest.approx(np.array(spec[robot]["acceleration_limit"]) / RAMP_TIME)
    assert jerk["extra_time"] >= 0.0
    assert audit(scenario, smooth, "trajectory_smooth.csv") == []
    assert audit(scenario, smooth) == []
    # A later run without --smooth removes the earlier smoothed file.
    assert main(["solve", str(scenario), "--out", str(smooth), "--no-figures"]) == 0
    assert not (smooth / "trajectory_smooth.csv").exists()


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("[0.0, 300.0]", "must be positive, got [0.0, 300.0]"),
        ("[300.0, -1.0]", "must be positive, got [300.0, -1.0]"),
        ("[300.0]", "must be two finite numbers, got [300.0]"),
        ('"fast"', "must be two finite numbers, got 'fast'"),
        ("[300.0, inf]", "must be two finite numbers, got [300.0, inf]"),
    ],
)
def test_an_invalid_jerk_limit_is_refused_with_exit_2_naming_robot_key_and_value(tmp_path, capsys, value, message):
    text = EXAMPLE.read_text().replace("jerk_limit = [200.0, 300.0]", f"jerk_limit = {value}")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["solve", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"robot2: key 'jerk_limit' {message}" in err
    assert not (tmp_path / "out").exists()
