"""Time laws at the physical limits: accuracy, limits between grid points, provable bounds, any sample rate."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from coordchart.chart import bundled_scenario_path
from coordchart.schedule import solve
from coordchart.schedule.best_known import ARM_OPTIMA, BEST_KNOWN
from coordchart.schedule.cli.main import main
from coordchart.schedule.model.timelaw import TimeLaw
from coordchart.schedule.timing.arms import arm_bound, arm_law
from coordchart.schedule.timing.laws import piece_grid
from coordchart.schedule.timing.passes import (
    JOINT_REFINEMENT,
    JOINT_WINDOW,
    _inner_rows,
    _maximal_profile,
    _segment_samples,
)
from support.cells import FEASIBLE, scenario, solved

#: (scenario, arm): a sharp corner (swap_c robot 1), blended corners, a plain line.
ARMS = [("swap_c", 0), ("swap_b", 1), ("transit_a", 0)]
REFERENCE_SEGMENTS = 20_000


def _reference_duration(name: str, arm: int) -> float:
    """The rows' law on a uniform 20,000-point grid per piece, resting at the sharp corners."""
    robot = scenario(name).robots[arm]
    stops = [0.0, *robot.corners, 1.0]
    total = 0.0
    for lo, hi in itertools.pairwise(stops):
        grid = np.unique(np.concatenate([np.linspace(lo, hi, REFERENCE_SEGMENTS + 1), robot.path.joints]))
        grid = grid[(grid >= lo) & (grid <= hi)]
        dq, ddq = _segment_samples(robot.evaluate, grid, interior=1, jumps=robot.path.joints)
        rows = _inner_rows(
            grid, dq, ddq, np.asarray(robot.arm.velocity_limit), np.asarray(robot.arm.acceleration_limit)
        )
        total += TimeLaw.from_grid(grid, np.sqrt(_maximal_profile(rows)[0])).duration
    return total


@pytest.mark.parametrize(("name", "arm"), ARMS)
def test_arm_law_is_within_half_a_permille_of_a_20000_point_reference(name, arm):
    law = arm_law(scenario(name), arm)
    reference = _reference_duration(name, arm)
    assert abs(law.duration / reference - 1.0) <= 5e-4, (law.duration, reference)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "arm"), ARMS)
def test_arm_law_holds_every_limit_between_its_grid_points(name, arm):
    """Forty points inside every interval of the law, through the exact joint path: no limit is exceeded."""
    sc = scenario(name)
    law, robot = arm_law(sc, arm), sc.robots[arm]
    fractions = np.linspace(0.0, 1.0, 42)[1:-1]
    times = (law.t[:-1, None] + np.diff(law.t)[:, None] * fractions[None, :]).ravel()
    s, sd, sdd = law.evaluate(times)
    _, dq, ddq = robot.evaluate(s)
    velocity = np.abs(dq * sd[:, None]) / np.asarray(robot.arm.velocity_limit)
    accel = np.abs(ddq * sd[:, None] ** 2 + dq * sdd[:, None]) / np.asarray(robot.arm.acceleration_limit)
    assert velocity.max() <= 1.0 and accel.max() <= 1.0
    assert accel.max() > 0.999  # the law does use its limits


@pytest.mark.slow
@pytest.mark.parametrize("name", FEASIBLE)
def test_arm_optima_agree_with_the_best_known_and_lie_above_their_bounds(name):
    """T1*, T2* at most 0.05 % above the converged optimum in BEST_KNOWN.md, and the provable bounds below both.

    Below it by up to 0.17 % where a path's curvature jumps (swap_b's robot 2: 1.26481 against 1.2669 s): the
    law's path acceleration may switch exactly there, where a grid segment across the jump (TOPPRA's own
    interpolation scheme, which that optimum extrapolates) holds one acceleration to both sides' limits and
    enters the tighter piece about 10 % slower. The dense limit check above covers such a path.

    The bound as solve() makes it, on a grid guided by the law, lies below a law refined to 1e-6 and within
    0.1 % of the law (measured 0.03-0.06 %); without the guide it is a bound too, within 0.5 %.
    """
    sc = scenario(name)
    for arm, known in enumerate(ARM_OPTIMA[name]):
        law = arm_law(sc, arm)
        guided, plain = arm_bound(sc, arm, law), arm_bound(sc, arm)
        assert (1.0 - 2e-3) * known <= law.duration <= (1.0 + 5e-4) * known
        fine = arm_law(sc, arm, convergence=1e-6).duration
        assert guided.duration <= fine and plain.duration <= fine
        assert guided.duration >= (1.0 - 1e-3) * law.duration  # a bound that is of use, not just true
        assert plain.duration >= (1.0 - 5e-3) * law.duration


@pytest.mark.parametrize("name", FEASIBLE)
def test_chart_bound_is_below_every_candidate_and_every_best_known_value(name):
    result = solved(name)
    assert result.chart_lower_bound <= BEST_KNOWN[name][0]
    for candidate in result.candidates:
        assert result.chart_lower_bound <= candidate.planned_duration, candidate.name
    assert result.optimality_gap == pytest.approx(result.duration / result.chart_lower_bound - 1.0)


@pytest.mark.parametrize("name", [n for n, (_, how) in BEST_KNOWN.items() if how.startswith("minimum delay")])
def test_exact_minimum_delay_reaches_the_best_known(name):
    """Within 0.1 % plus one 1 ms step of the best known minimum-delay schedule."""
    result = solved(name)
    delays = [d for key, d in result.baselines.items() if key.startswith("min_delay") and d is not None]
    assert min(delays) <= BEST_KNOWN[name][0] * 1.001 + result.dt


@pytest.mark.parametrize(("name", "first"), [("transit_a", 0), ("swap_b", 1)])
def test_the_least_delay_is_the_one_whole_window_checks_find(name, first, monkeypatch):
    """Checking an unsafe delay first where the last one came closest settles only unsafe ones: with no such
    samples (every delay checked over its whole window) the bisection finds the same delay."""
    from coordchart.chart.coordination import build_chart
    from coordchart.schedule.planning import baselines
    from coordchart.schedule.timing.arms import arm_profiles

    cell = scenario(name)
    chart, profiles = build_chart(cell), arm_profiles(cell)
    shortcut = baselines.min_delay(cell, chart, profiles, first)
    monkeypatch.setattr(baselines, "NEAR_SAMPLES", 0)
    whole = baselines.min_delay(cell, chart, profiles, first)
    assert shortcut is not None and whole is not None
    # The same decisions give the same delay; one wrongly called unsafe would move it by a bracket step or more.
    tolerance = baselines.DELAY_TOLERANCE
    assert shortcut.duration == pytest.approx(whole.duration, abs=tolerance)
    assert shortcut.laws[1 - first].start == pytest.approx(whole.laws[1 - first].start, abs=tolerance)
    assert whole.laws[1 - first].start > 0.0  # the follower waits


@pytest.mark.slow
@pytest.mark.parametrize("name", ["swap_b", "transit_a"])
def test_one_plan_at_every_controller_rate(name):
    """1 kHz to 20 Hz: the same plan, stretched by less than one step onto the sample grid, every check passing."""
    plans = {}
    for dt in (0.001, 0.004, 0.008, 0.02, 0.05):
        result = solved(name) if dt == 1e-3 else solve(scenario(name), dt=dt)
        assert result.verification.passed, result.verification.failures
        assert 0.0 <= result.duration - result.best.planned_duration < dt + 1e-12
        assert result.trajectory.t[-1] == result.duration
        plans[dt] = (result.method, result.best.planned_duration, result.baselines["sequential_robot1_first"] is None)
    assert len(set(plans.values())) == 1, plans


@pytest.mark.parametrize("dt", ["2", "0", "-0.001", "1e-5", "inf", "nan", "1e-12"])
def test_a_sample_step_out_of_range_is_refused_with_exit_2(tmp_path, capsys, dt):
    assert main(["solve", str(bundled_scenario_path("transit_b")), "--out", str(tmp_path), "--dt", dt]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--dt" in err and "0.0001" in err and "0.05" in err
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_summary_reports_the_gap_and_the_arm_optima(tmp_path):
    assert main(["solve", str(bundled_scenario_path("swap_c")), "--out", str(tmp_path), "--no-figures"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["optimality_gap"] == pytest.approx(summary["duration"] / summary["chart_lower_bound"] - 1, abs=1e-8)
    assert summary["robot_optimal_durations"] == pytest.approx(list(solved("swap_c").robot_durations), abs=1e-9)
    assert summary["duration"] == round(summary["duration"], 9)


@pytest.mark.parametrize("count", [1, 3, 2_000])
def test_the_grid_around_path_joints_grows_with_the_length_they_cover(count):
    """Windows of overlapping joints share one finer lattice: each joint is a grid point, the spacing within a
    window is the lattice's, and thousands of joints add no more than themselves to it."""
    segments = 256
    jitter = np.random.default_rng(count).uniform(-0.2, 0.2, count) / count
    joints = np.linspace(0.05, 0.95, count) + 0.9 * jitter
    grid = piece_grid(0.0, 1.0, segments, joints)
    assert len(grid) <= (segments + 1) + (segments * JOINT_REFINEMENT + 1) + count
    assert np.isin(joints, grid).all()
    spacing = np.diff(grid)
    middle = 0.5 * (grid[:-1] + grid[1:])
    near = np.min(np.abs(middle[:, None] - joints[None, :]), axis=1) < 0.5 * JOINT_WINDOW
    assert spacing[near].max() <= 1.0 / (segments * JOINT_REFINEMENT) * (1.0 + 1e-9)
