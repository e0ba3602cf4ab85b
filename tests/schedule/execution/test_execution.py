"""Timing margin, handshakes and fault replay (schedule.execution), checked on the exact geometry."""

from __future__ import annotations

import functools
import json
import zlib

import numpy as np
import pytest
from coordchart.schedule.checking.verify import link_surface_distance
from coordchart.schedule.execution.clocks import CLOCK_SHARE, REPLAY_STEP, Clocks
from coordchart.schedule.execution.handshakes import PAIRS, handshakes, handshakes_json
from coordchart.schedule.execution.margin import (
    LAG_CHECK_STEP,
    LAG_SAMPLES,
    LAG_TOLERANCE,
    TABLE_STEP,
    PlanTable,
    _LagCheck,
    chart_timing_margin,
    lag_slack,
)
from coordchart.schedule.execution.plan import HandshakePlan
from coordchart.schedule.execution.practice import practice
from coordchart.schedule.execution.replay import Faults, replay
from coordchart.schedule.io.files import commit_all, json_writer
from coordchart.schedule.model.motion import joint_motion
from support.cells import FEASIBLE, solved
from support.independent_check import POSITION_ROUNDING

#: Random fault draws per bundled scenario (7 scenarios: over 1,000 in all).
DRAWS = 143


@functools.cache
def margin_of(name: str) -> float:
    return solved(name).timing_margin


@functools.cache
def conditions_of(name: str, pairs: int = PAIRS):
    result = solved(name)
    return tuple(handshakes(result.chart, result.best.motion, pairs))


def perturbed_gap(name: str, offsets, times) -> np.ndarray:
    """Link-surface gap minus clearance when arm i runs at plan time ``t + offsets[i](t)`` (exact distances)."""
    result = solved(name)
    motion, scenario = result.best.motion, result.scenario
    s = np.column_stack([motion.progress(times + offset(times))[0][:, i] for i, offset in enumerate(offsets)])
    q = joint_motion(scenario, s, np.zeros_like(s), np.zeros_like(s))[0]
    return link_surface_distance(scenario, q) - scenario.clearance


def critical_times(name: str, lag: float) -> np.ndarray:
    """Plan times around where robot 2 lagging by ``lag`` comes closest, every microsecond over 4 ms."""
    result = solved(name)
    coarse = np.linspace(-0.1, result.best.motion.duration + 0.1, 20001)
    gap = perturbed_gap(name, (lambda t: 0.0 * t, lambda t: 0.0 * t - lag), coarse)
    centre = coarse[int(np.argmin(gap))]
    return np.linspace(centre - 2e-3, centre + 2e-3, 4001)


@pytest.mark.slow
@pytest.mark.parametrize("name", FEASIBLE)
def test_timing_margin_agrees_with_the_chart_reading(name):
    result = solved(name)
    estimate = chart_timing_margin(result.chart, PlanTable.of(result.best.motion))
    tau = margin_of(name)
    # The chart sees only its columns' obstacle points, so it can only overestimate (to the table step).
    assert 0.0 < tau <= estimate + 2.0 * TABLE_STEP


@pytest.mark.parametrize("name", ["transit_a", "swap_c", "corridor"])
def test_the_prefiltered_lag_check_decides_as_the_full_exact_check(name):
    """Lags around the margin and far beyond it: the check that evaluates only the times its Lipschitz bound
    cannot clear says "collides" exactly when the exact slack at every check time has a negative value."""
    result = solved(name)
    motion = result.best.motion
    tau = margin_of(name)
    lags = np.concatenate([np.linspace(-6.0, 6.0, 25) * tau, [-0.05, -0.01, 0.01, 0.05]])
    # Tabulated for every lag, and for lags up to the margin only (the others then read no table: all doubtful).
    checks = [
        _LagCheck.of(result.scenario, result.chart, motion, PlanTable.of(motion), reach) for reach in (np.inf, tau)
    ]
    for step in (LAG_CHECK_STEP, LAG_CHECK_STEP / 4):
        # The windows depend on the zones alone, not on the reach: one exact answer for both checks.
        exact = [lag_slack(result.scenario, motion, lag, step, checks[0].window(lag, step)) < 0.0 for lag in lags]
        assert any(exact) and not all(exact)
        for check in checks:
            assert [check.collides(lag, step) for lag in lags] == exact
            assert check.collisions(lags, step).tolist() == exact


@pytest.mark.parametrize("name", ["transit_b", "swap_a", "corridor"])
def test_the_first_colliding_lag_is_the_one_a_scan_lag_by_lag_finds(name):
    """The scan checks its lags in one evaluation: the same bracket and bisection as checking them one by one,
    the least first, and stopping at the first that collides."""
    result = solved(name)
    motion = result.best.motion
    table = PlanTable.of(motion)
    span = 4.0 * chart_timing_margin(result.chart, table) + 4.0 * TABLE_STEP
    check = _LagCheck.of(result.scenario, result.chart, motion, table, reach=span)
    for sign in (1.0, -1.0):
        assert check.first_colliding(sign, span) == _first_colliding_lag_by_lag(check, sign, span)


def _first_colliding_lag_by_lag(check, sign: float, span: float) -> float:
    clear = 0.0
    for size in np.linspace(0.0, span, LAG_SAMPLES + 1)[1:]:
        if check.collides(sign * size):
            lo, hi = clear, float(size)
            while hi - lo > min(LAG_TOLERANCE, 0.01 * hi):
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if check.collides(sign * mid, LAG_CHECK_STEP / 4) else (mid, hi)
            return lo
        clear = float(size)
    return np.inf


@pytest.mark.slow
@pytest.mark.parametrize("name", FEASIBLE)
def test_shifts_within_the_margin_never_collide_and_beyond_it_some_do(name):
    tau = margin_of(name)
    everywhere = np.linspace(-0.1, solved(name).best.motion.duration + 0.1, 20001)
    colliding = []
    for sign in (1.0, -1.0):
        # Arm 1 early and arm 2 late (or the reverse) by 0.9 tau each: the worst case inside the margin.
        inside = (lambda t, d=sign * 0.9 * tau: 0.0 * t + d, lambda t, d=sign * 0.9 * tau: 0.0 * t - d)
        times = np.concatenate([everywhere, critical_times(name, 2.0 * sign * tau)])
        assert perturbed_gap(name, inside, times).min() >= 0.0
        beyond = (lambda t, d=sign * 1.1 * tau: 0.0 * t + d, lambda t, d=sign * 1.1 * tau: 0.0 * t - d)
        colliding.append(perturbed_gap(name, beyond, critical_times(name, 2.2 * sign * tau)).min() < 0.0)
    assert any(colliding)


@pytest.mark.slow
@pytest.mark.parametrize("name", FEASIBLE)
def test_one_arm_alone_may_shift_by_twice_the_margin(name):
    # Both arms may each be tau off, so one arm alone may be up to 2 tau late or early, each arm, each sign.
    tau = margin_of(name)
    everywhere = np.linspace(-0.1, solved(name).best.motion.duration + 0.1, 20001)
    still = lambda t: 0.0 * t  # noqa: E731
    colliding = []
    for arm in (0, 1):
        for sign in (1.0, -1.0):
            # Robot 2 at t + d lags robot 1 by -d; robot 1 at t + d, by +d.
            lag = -sign if arm == 1 else sign
            shift = lambda t, d=sign * 1.8 * tau: 0.0 * t + d  # noqa: E731
            offsets = (still, shift) if arm == 1 else (shift, still)
            times = np.concatenate([everywhere, critical_times(name, lag * 1.8 * tau)])
            assert perturbed_gap(name, offsets, times).min() >= 0.0
            beyond = lambda t, d=sign * 2.2 * tau: 0.0 * t + d  # noqa: E731
            offsets = (still, beyond) if arm == 1 else (beyond, still)
            colliding.append(perturbed_gap(name, offsets, critical_times(name, lag * 2.2 * tau)).min() < 0.0)
    assert any(colliding)


@pytest.mark.parametrize("name", FEASIBLE[:3])
def test_time_varying_errors_within_the_margin_never_collide(name):
    tau = margin_of(name)
    rng = np.random.default_rng(7)
    times = np.linspace(-0.1, solved(name).best.motion.duration + 0.1, 20001)
    for _ in range(5):
        phases, rates = rng.uniform(0, 2 * np.pi, 2), rng.uniform(5.0, 200.0, 2)
        offsets = tuple(lambda t, p=p, r=r: 0.9 * tau * np.sin(r * t + p) for p, r in zip(phases, rates, strict=True))
        assert perturbed_gap(name, offsets, times).min() >= 0.0


def forbidden(conditions, s1, s2) -> np.ndarray:
    """Whether chart points fall in a quadrant some handshake forbids."""
    inside = np.zeros(s1.shape, dtype=bool)
    for c in conditions:
        waiting, other = (s2, s1) if c.waiting == 2 else (s1, s2)
        inside |= (waiting > c.wait_s) & (other < c.passed_s)
    return inside


@pytest.mark.parametrize("name", FEASIBLE)
def test_staircases_enclose_every_obstacle_point_of_the_exact_geometry(name):
    result = solved(name)
    grid = np.linspace(0.0, 1.0, 301)
    s1, s2 = np.meshgrid(grid, grid, indexing="ij")
    blocked = result.scenario.slack(s1, s2) < 0.0
    assert blocked.any()
    for pairs in (1, 4, 8):
        assert np.all(forbidden(conditions_of(name, pairs), s1, s2)[blocked])


@pytest.mark.parametrize("name", FEASIBLE)
def test_more_pairs_forbid_less_of_the_chart(name):
    grid = np.linspace(0.0, 1.0, 301)
    s1, s2 = np.meshgrid(grid, grid, indexing="ij")
    coarse, fine = forbidden(conditions_of(name, 1), s1, s2), forbidden(conditions_of(name, 8), s1, s2)
    assert np.all(coarse[fine])
    assert len(conditions_of(name, 8)) > len(conditions_of(name, 1))


def test_handshakes_json_has_the_contract_shape(tmp_path):
    result = solved("transit_a")
    document = handshakes_json(result.scenario, margin_of("transit_a"), list(conditions_of("transit_a")))
    path = tmp_path / "handshakes.json"
    commit_all([(path, json_writer(document))])
    read = json.loads(path.read_text())
    assert set(read) == {"timing_margin", "handshakes"} and read["handshakes"]
    for entry in read["handshakes"]:
        assert set(entry) == {"waiting", "wait_at", "until", "passed"}
        assert {entry["waiting"], entry["until"]} == {1, 2}
        for key, robot in (("wait_at", entry["waiting"]), ("passed", entry["until"])):
            point = entry[key]
            assert set(point) == {"s", "q", "t"}
            q = result.scenario.robots[robot - 1].positions(np.array([point["s"]]))[0]
            np.testing.assert_allclose(point["q"], q, atol=1e-12)
            planned = PlanTable.of(result.best.motion).s[:, robot - 1]
            times = PlanTable.of(result.best.motion).t
            assert np.interp(point["t"], times, planned) == pytest.approx(point["s"], abs=1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("name", FEASIBLE)
def test_with_handshakes_no_random_fault_collides_and_every_run_finishes(name):
    result = solved(name)
    motion = result.best.motion
    faults = Faults.random(np.random.default_rng(zlib.crc32(name.encode())), DRAWS, motion.duration)
    runs = replay(result.scenario, motion, faults, list(conditions_of(name)))
    assert runs.min_clearance.min() >= result.scenario.clearance
    # Every sample of every run respects every condition: the staircase argument is what keeps them clear.
    assert not forbidden(conditions_of(name), runs.s[..., 0], runs.s[..., 1]).any()
    assert np.all(np.isfinite(runs.cycle_time))
    # Every run is at least as long as its plan slowed by its faults could be.
    assert np.all(runs.cycle_time >= motion.duration - 1e-3)


@pytest.mark.slow
@pytest.mark.parametrize("name", FEASIBLE)
def test_timed_replay_collides_once_a_late_start_exceeds_the_margin(name):
    result = solved(name)
    motion, scenario = result.best.motion, result.scenario
    # Run 0 on time, runs 1-2 robot 1 or 2 100 ms late, runs 3-4 one replay step late (the least late start
    # the replay resolves, still over twice the margin).
    delays = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.1], [REPLAY_STEP, 0.0], [0.0, REPLAY_STEP]])
    faults = Faults(delays, np.ones((5, 2)), np.zeros((5, 2, 0, 2)))
    timed = replay(scenario, motion, faults)
    assert timed.min_clearance[0] >= scenario.clearance
    assert timed.cycle_time[0] == pytest.approx(motion.duration, abs=1.5e-3)
    assert REPLAY_STEP > 2.0 * margin_of(name)
    assert timed.min_clearance[1:3].min() < scenario.clearance
    assert timed.min_clearance[3:].min() < scenario.clearance
    guarded = replay(scenario, motion, faults, list(conditions_of(name)))
    assert guarded.min_clearance.min() >= scenario.clearance


@pytest.mark.slow
def test_replayed_clearance_matches_the_independent_distance():
    result = solved("swap_b")
    runs = replay(result.scenario, result.best.motion, Faults.late(1, [0.15]), list(conditions_of("swap_b")))
    trajectory = runs.trajectory(result.scenario)
    exact = link_surface_distance(result.scenario, trajectory.q[::2]).min()
    assert exact == pytest.approx(runs.min_clearance[0], abs=1e-6)
    assert trajectory.t[-1] == pytest.approx(runs.cycle_time[0])
    assert trajectory.s[-1] == pytest.approx([1.0, 1.0], abs=1e-9)


@pytest.mark.slow
def test_practice_is_one_interlock_handshake_and_stays_safe_under_a_late_leader():
    result = solved("transit_a")
    own, rule = practice(result.scenario, result.chart)
    assert len(rule) == 1
    leader = rule[0].until - 1
    runs = replay(result.scenario, own, Faults.late(leader, [0.0, 0.1, 0.3]), rule)
    assert runs.min_clearance.min() >= result.scenario.clearance
    # The follower waits for the leader to leave: a later leader can only lengthen the cycle.
    assert np.all(np.diff(runs.cycle_time) >= 0.0) and runs.cycle_time[-1] > runs.cycle_time[0]
    # Without the handshake the same arms collide (the interlock is what keeps them apart).
    assert replay(result.scenario, own, Faults.none()).min_clearance[0] < result.scenario.clearance


@pytest.mark.slow
def test_cli_solve_writes_handshakes_and_the_margin(tmp_path, capsys):
    from coordchart.chart import bundled_scenario_path
    from coordchart.schedule.cli.main import main

    assert (
        main(["solve", str(bundled_scenario_path("transit_a")), "--out", str(tmp_path), "--no-figures", "--handshakes"])
        == 0
    )
    line = capsys.readouterr().out
    assert "timing margin" in line
    summary = json.loads((tmp_path / "summary.json").read_text())
    document = json.loads((tmp_path / "handshakes.json").read_text())
    assert summary["timing_margin"] == pytest.approx(margin_of("transit_a"), rel=1e-6)
    assert document["timing_margin"] == summary["timing_margin"]
    assert len(document["handshakes"]) == len(conditions_of("transit_a"))


@pytest.mark.slow
def test_cli_replay_writes_the_replayed_trajectory(tmp_path, capsys):
    from coordchart.chart import bundled_scenario_path
    from coordchart.schedule.cli.main import main
    from coordchart.schedule.io.files import CSV_COLUMNS, read_trajectory

    path = str(bundled_scenario_path("transit_a"))
    assert main(["replay", path, "--out", str(tmp_path), "--delay", "robot1:0.2", "--handshakes"]) == 0
    line = capsys.readouterr().out
    assert "clear" in line and "COLLIDES" not in line
    assert (tmp_path / "trajectory.csv").read_text().splitlines()[0] == CSV_COLUMNS
    trajectory = read_trajectory(tmp_path / "trajectory.csv")
    assert trajectory.s[0] == pytest.approx([0.0, 0.0]) and trajectory.s[-1] == pytest.approx([1.0, 1.0])
    assert link_surface_distance(solved("transit_a").scenario, trajectory.q).min() >= 0.5
    assert main(["replay", path, "--out", str(tmp_path), "--delay", "robot1:0.2"]) == 4
    assert "COLLIDES" in capsys.readouterr().out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["collided"] and summary["min_clearance"] < summary["clearance"] == 0.5
    late, on_time = summary["robots"]
    assert late["late_start"] == 0.2 and late["late"] >= 0.2 and on_time["late"] == 0.0
    assert late["late"] == pytest.approx(late["late_start"] + late["paused"] + late["waits"] + late["slowed"])
    assert main(["replay", path, "--out", str(tmp_path), "--delay", "robot3:0.2"]) == 2
    assert "--delay robot3:0.2: the scenario has robot1 to robot2" in capsys.readouterr().err


def finite_difference_ratios(scenario, trajectory) -> np.ndarray:
    """Largest |velocity| and |acceleration| over the limits, per robot (2, 2), as tests/support/independent_check.py
    reads them: divided differences of the positions, and the exported qd/qdd columns."""
    dt = trajectory.t[1] - trajectory.t[0]
    ratios = []
    for i, arm in enumerate(scenario.arms):
        q = trajectory.q[:, 2 * i : 2 * i + 2]
        vlim, alim = np.asarray(arm.velocity_limit), np.asarray(arm.acceleration_limit)
        velocity = (np.abs(np.diff(q, axis=0)) / dt - 2 * POSITION_ROUNDING / dt) / vlim
        accel = (np.abs(np.diff(q, 2, axis=0)) / dt**2 - 4 * POSITION_ROUNDING / dt**2) / alim
        exported = max(
            (np.abs(trajectory.qd[:, 2 * i : 2 * i + 2]) / vlim).max(),
            (np.abs(trajectory.qdd[:, 2 * i : 2 * i + 2]) / alim).max(),
        )
        ratios.append((max(velocity.max(), accel.max()), exported))
    return np.array(ratios)


def every_kind_of_fault(duration: float) -> Faults:
    """On time, each arm 0.1 s late, each arm paused mid-motion, each arm at 70 % speed, and four random draws."""
    n = 7
    delay, share, pauses = np.zeros((n, 2)), np.ones((n, 2)), np.zeros((n, 2, 2, 2))
    delay[1, 0] = delay[2, 1] = 0.1
    pauses[3, 0, 0] = pauses[4, 1, 0] = (0.4 * duration, 0.1)
    share[5, 0] = share[6, 1] = 0.7
    random = Faults.random(np.random.default_rng(3), 4, duration)
    return Faults(
        np.vstack([delay, random.delay]), np.vstack([share, random.share]), np.concatenate([pauses, random.pauses])
    )


@pytest.mark.slow
@pytest.mark.parametrize("name", ["corridor", "swap_b"])
def test_clock_budgets_hold_the_plan_between_its_table_times(name):
    """A clock's rate change ``dc/dt`` is budgeted on the plan's extremes over the step ahead of each table time,
    so that ``c^2 a + v dc/dt`` stays within the limits. A stretch between two knots of the plan may be shorter
    than the table step (a finely timed corridor curve had a 66 us burst at the full acceleration limit between
    two table times, and a replay with robot 1 paused reached 1.017 of robot 2's limit), so the budget must
    hold wherever the plan is read, not just at the table times: checked at 400k random plan times, for clock
    rates from 0.2 to 1 and both ends of the allowed change. Budgeted on the table times alone, the corridor's
    schedule allowed 1.028 of a limit."""
    result = solved(name)
    scenario, motion = result.scenario, result.best.motion
    clocks = Clocks.of(scenario, motion)
    times = np.sort(np.random.default_rng(7).uniform(0.0, motion.duration, 400_000))
    _, v, a = joint_motion(scenario, *motion.progress(times))
    v, a = v.reshape(-1, 2, 2), a.reshape(-1, 2, 2)
    k = np.minimum((times / clocks.table.t[1]).astype(int), len(clocks.table.t) - 1)
    index = np.column_stack([k, k])
    for rate in (0.2, 0.6, 1.0):
        c = np.full((len(times), 2), rate)
        for change in clocks.window(index).rate_change(c, CLOCK_SHARE):
            joint_accel = rate**2 * a + v * change[..., None]
            assert np.all(np.abs(joint_accel) <= clocks.limit[None]), (rate, np.abs(joint_accel / clocks.limit).max())


@pytest.mark.slow
@pytest.mark.parametrize("name", FEASIBLE)
def test_replayed_trajectories_keep_every_joint_within_its_limits(name):
    result = solved(name)
    motion, scenario = result.best.motion, result.scenario
    faults = every_kind_of_fault(motion.duration)
    for conditions in (None, list(conditions_of(name))):
        runs = replay(scenario, motion, faults, conditions)
        for run in range(faults.runs):
            ratios = finite_difference_ratios(scenario, runs.trajectory(scenario, run))
            assert ratios.max() <= 1.0, (conditions is not None, run, ratios)
    # A pause stops the arm within its limits, so it still travels its braking distance after the pause begins.
    paused = replay(scenario, motion, Faults(np.zeros((1, 2)), np.ones((1, 2)), faults.pauses[3:4]))
    begins = round(0.4 * motion.duration / REPLAY_STEP)
    assert paused.s[begins + 5, 0, 0] > paused.s[begins, 0, 0]


@pytest.mark.slow
def test_cli_replay_injects_pauses_and_slowed_arms_within_the_limits(tmp_path, capsys):
    from coordchart.chart import bundled_scenario_path
    from coordchart.schedule.cli.main import main
    from coordchart.schedule.io.files import read_trajectory

    path = str(bundled_scenario_path("swap_b"))
    faults = ["--delay", "robot2:0.05", "--pause", "robot1:0.3:0.2", "--pause", "robot1:0.9:0.1"]
    faults += ["--slow", "robot2:0.8"]
    assert main(["replay", path, "--out", str(tmp_path), *faults, "--handshakes"]) == 0
    line = capsys.readouterr().out
    assert "robot1 paused 0.2 s at 0.3 s" in line and "robot2 at 80 % speed" in line and "clear" in line
    trajectory = read_trajectory(tmp_path / "trajectory.csv")
    scenario = solved("swap_b").scenario
    assert finite_difference_ratios(scenario, trajectory).max() <= 1.0
    # Slower and paused: longer than the plan by at least the pauses.
    assert trajectory.t[-1] > solved("swap_b").duration + 0.3


@pytest.mark.parametrize(
    ("flag", "value"),
    [
        ("--pause", "robot1:0.4"),
        ("--pause", "robot2:-1:0.1"),
        ("--slow", "robot2:0"),
        ("--slow", "robot1:1.5"),
        ("--delay", "robot2:inf"),
        ("--delay", "arm2:0.1"),
    ],
)
def test_cli_replay_refuses_a_malformed_fault_in_one_sentence(tmp_path, capsys, flag, value):
    from coordchart.schedule.cli.main import main

    with pytest.raises(SystemExit) as exit_info:
        main(["replay", "--out", str(tmp_path / "out"), flag, value])
    assert exit_info.value.code == 2
    error = capsys.readouterr().err.strip().splitlines()[-1]
    assert flag in error and repr(value) in error
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
@pytest.mark.parametrize("name", FEASIBLE)
def test_no_position_handshake_can_be_free_on_time_for_the_minimum_time_plan(name):
    """Why handshakes cost time on time (see the module's docstring), on the exact geometry.

    Some planned instant ``theta`` has the following arm so close below (or
    left of) a chart obstacle that even braking at its full joint limits with
    no loss to the path's curvature, it could not stop short of the obstacle
    if the leading arm stood still at its planned position. That situation is
    a fault of the model: the leader pauses (for good) so that it comes to
    rest at its plan position of ``theta``, and the follower starts late
    enough to get there after it. Up to ``theta`` the follower then sees every
    condition met at least as early in its own plan time as on time, so if on
    time it never brakes, it does not brake here either, and collides.
    Hence every safe set of position handshakes makes the follower brake on
    time (replay's controller: braking depends only on which conditions are
    met now).
    """
    result = solved(name)
    scenario, table = result.scenario, PlanTable.of(result.best.motion, 1e-3)
    conflicts = 0
    for arm in (0, 1):
        s, sd = table.s[:, arm], table.sd[:, arm]
        steep = np.maximum(np.abs(scenario.robots[arm].evaluate(s)[1]), 1e-12)
        braking = (np.asarray(scenario.arms[arm].acceleration_limit)[None] / steep).min(axis=1)
        reach = s[:, None] + (sd**2 / (2.0 * braking))[:, None] * np.linspace(0.0, 1.0, 50)[None]
        other = np.repeat(table.s[:, 1 - arm, None], 50, axis=1)
        pair = (reach, other) if arm == 0 else (other, reach)
        conflicts += int((scenario.slack(np.minimum(pair[0], 1.0), np.minimum(pair[1], 1.0)) < 0.0).any(axis=1).sum())
    assert conflicts > 0
    # So the safe replay on time is slower than the plan.
    on_time = replay(scenario, result.best.motion, Faults.none(), list(conditions_of(name))).cycle_time[0]
    assert on_time > result.duration + REPLAY_STEP


@functools.cache
def handshake_planned(name: str):
    """The bundled scenario solved with ``handshake_plan=True``."""
    from coordchart.schedule import solve

    return solve(solved(name).scenario, handshake_plan=True)


def _too_fast_handshake_plans(monkeypatch, failing: int) -> list:
    """Make the first ``failing`` handshake plans 10 % too fast (over their limits); the calls are listed."""
    import coordchart.schedule.execution.plan as execution

    real, calls = execution.handshake_plan, []

    def too_fast(scenario, chart, motion, *args):
        plan = real(scenario, chart, motion, *args)
        calls.append(motion)
        return plan if len(calls) > failing else HandshakePlan(plan.motion.scaled(0.9), plan.conditions)

    monkeypatch.setattr(execution, "handshake_plan", too_fast)
    return calls


@pytest.mark.slow
def test_a_handshake_plan_that_fails_verification_falls_back_to_the_next_schedule(monkeypatch):
    """The fastest schedule's handshake plan fails: the next one's is returned, the failure recorded."""
    from coordchart.schedule import solve

    calls = _too_fast_handshake_plans(monkeypatch, failing=1)
    plain = solved("transit_a")
    result = solve(plain.scenario, handshake_plan=True)
    assert len(calls) == 2 and result.verification.passed
    assert result.provenance == plain.candidates[1].provenance.then("handshake plan")
    assert "of its limit" in result.rejected[plain.candidates[0].provenance.then("handshake plan").label]


@pytest.mark.slow
def test_when_no_handshake_plan_verifies_the_solve_fails_after_three_tries(monkeypatch):
    from coordchart.errors import PlanningError
    from coordchart.schedule import solve

    calls = _too_fast_handshake_plans(monkeypatch, failing=99)
    with pytest.raises(PlanningError, match="the handshake plan of none of the 3 fastest schedules"):
        solve(solved("transit_a").scenario, handshake_plan=True)
    assert len(calls) == 3


@pytest.mark.slow
@pytest.mark.parametrize("name", FEASIBLE)
def test_the_handshake_plan_never_waits_on_time_and_stays_clear_under_faults(name):
    """Run with its handshakes on time it finishes exactly when it plans to, never braking for a wait point;
    under random faults it stays clear. It is verified like every schedule, and it pays for
    safety under any timing: it is slower than the minimum-time plan, and no faster than that plan run with
    its handshakes on time (the same braking, on more cautious stopping curves)."""
    planned, fastest = handshake_planned(name), solved(name)
    scenario, motion = planned.scenario, planned.best.motion
    conditions = handshakes(planned.chart, motion)
    assert planned.verification.passed and planned.method == "handshake plan"
    assert [(c.wait_s, c.passed_s) for c in conditions] == [(c.wait_s, c.passed_s) for c in conditions_of(name)]
    on_time = replay(scenario, motion, Faults.none(), conditions)
    assert on_time.waits[0].sum() == 0.0 and on_time.stops[0].sum() == 0
    assert on_time.rate[: round(planned.duration / REPLAY_STEP)].min() == pytest.approx(1.0)
    assert on_time.cycle_time[0] == pytest.approx(planned.duration, abs=1e-9)
    braked = replay(scenario, fastest.best.motion, Faults.none(), list(conditions_of(name))).cycle_time[0]
    assert fastest.duration < braked <= planned.duration
    faults = Faults.random(np.random.default_rng(zlib.crc32(name.encode()) + 1), DRAWS // 4, motion.duration)
    runs = replay(scenario, motion, faults, conditions)
    assert runs.min_clearance.min() >= scenario.clearance and np.all(np.isfinite(runs.cycle_time))


@pytest.mark.slow
def test_the_handshake_plan_keeps_its_arms_on_their_clocks_within_the_limits():
    """ds/dt of the clocked plan is the derivative of s (central differences at 0.1 ms), d2s/dt2 that of ds/dt,
    and it passed verification (joint limits with no allowance, clearance on the exact geometry)."""
    planned = handshake_planned("swap_c")
    motion = planned.best.motion
    t = np.linspace(0.0, motion.duration, 20001)
    s, sd, sdd = motion.progress(t)
    step = t[1] - t[0]
    np.testing.assert_allclose((s[2:] - s[:-2]) / (2 * step), sd[1:-1], atol=2 * step * np.abs(sdd).max())
    # d2s/dt2 jumps (bang-bang laws, the clock's rate changes): each step's mean lies between its ends' values,
    # up to how much d2s/dt2 varies within the step besides (0.1 % of its range).
    mean = np.diff(sd, axis=0) / step
    tolerance = 1e-3 * np.abs(sdd).max()
    assert np.all(mean >= np.minimum(sdd[:-1], sdd[1:]) - tolerance)
    assert np.all(mean <= np.maximum(sdd[:-1], sdd[1:]) + tolerance)
    assert planned.verification.passed


@pytest.mark.slow
def test_cli_solve_writes_the_handshake_plan_and_refuses_it_with_a_jerk_limit(tmp_path, capsys):
    from coordchart.chart import bundled_scenario_path
    from coordchart.schedule.cli.main import main
    from support.independent_check import audit

    path = bundled_scenario_path("transit_a")
    assert main(["solve", str(path), "--out", str(tmp_path), "--no-figures", "--handshake-plan"]) == 0
    assert "handshake plan" in capsys.readouterr().out
    summary = json.loads((tmp_path / "summary.json").read_text())
    document = json.loads((tmp_path / "handshakes.json").read_text())
    assert summary["duration"] == pytest.approx(handshake_planned("transit_a").duration)
    assert summary["method"] == "handshake plan" and document["handshakes"]
    assert audit(path, tmp_path) == []
    assert main(["solve", str(path), "--out", str(tmp_path / "smooth"), "--handshake-plan", "--smooth"]) == 2
    assert "--handshake-plan" in capsys.readouterr().err and not (tmp_path / "smooth").exists()


@pytest.mark.slow
def test_on_a_free_chart_the_handshake_plan_is_the_plan_itself():
    """Nothing to wait for: no handshakes, and the plan verifies unchanged (it ends exactly at rest at s = 1)."""
    from coordchart.schedule import solve
    from support.cells import variant

    far = variant(
        "transit_a",
        robot2__base=[157.9, -2.7],
        robot2__path={"type": "line", "start": [168.94, 21.29], "end": [121.6, 27.02]},
    )
    planned, fastest = solve(far, handshake_plan=True), solve(far)
    assert planned.chart.is_free() and not handshakes(planned.chart, planned.best.motion)
    assert planned.verification.passed and planned.duration == pytest.approx(fastest.duration, abs=1e-9)


#: Cells found by fuzzing the handshake plan. In the first the obstacle runs from s1 = 0 to s2 = 1, so only
#: robot 1 may pass first, and the plan grazes the padded raster at its middle column. In the second robot 1
#: waits just before its sharp corner, braking into it.
GRAZING_CELL = """
[schedule]
clearance = 0.3
[robot1]
base = [0.0, 0.0]
links = [35.0, 25.0]
radius = 2.5
elbow = -1
velocity_limit = [6.498, 8.557]
acceleration_limit = [16.878, 10.133]
path = { type = "line", start = [28.26, 42.24], end = [-24.05, 30.35] }
[robot2]
base = [57.24, -3.26]
links = [35.0, 25.0]
elbow = 1
velocity_limit = [1.829, 6.555]
acceleration_limit = [15.312, 46.509]
path = { type = "line", start = [66.26, 38.92], end = [16.39, 21.74] }
"""
CORNER_CELL = """
[schedule]
clearance = 0.0
[robot1]
base = [0.0, 0.0]
links = [37.0, 25.0]
elbow = -1
velocity_limit = [1.357, 4.835]
acceleration_limit = [20.374, 19.222]
path = { type = "polyline", points = [[-16.82, 42.68], [29.39, 33.98], [18.15, 22.48]], blend = 0.0 }
[robot2]
base = [73.09, 2.91]
links = [37.0, 25.0]
radius = 1.0
elbow = 1
velocity_limit = [3.654, 4.169]
acceleration_limit = [3.785, 41.101]
path = { type = "polyline", points = [[75.57, 26.22], [39.68, 30.55], [55.8, 38.77]], blend = 0.0 }
"""


#: Fuzzed cells whose handshake plans, replayed under faults with their handshakes, went wrong. In the first,
#: with robot 1 slowed to 86 % and paused twice, robot 1's clock stops 1.35 us of plan time short of the end. In
#: the second, robot 2 runs late and robot 1 must stop at a wait point its plan passes moving.
ARRIVAL_CELL = """
[schedule]
clearance = 0.3
[robot1]
base = [0.0, 0.0]
links = [37.0, 25.0]
radius = 1.0
elbow = -1
velocity_limit = [5.026, 1.213]
acceleration_limit = [13.223, 34.996]
path = { type = "polyline", points = [[-20.28, 44.25], [27.58, 31.96], [10.1, 27.67]], blend = 1.5 }
[robot2]
base = [66.37, 1.37]
links = [37.0, 25.0]
radius = 1.0
elbow = 1
velocity_limit = [0.847, 4.833]
acceleration_limit = [28.197, 14.135]
path = { type = "polyline", points = [[76.33, 30.69], [41.07, 26.87], [53.25, 40.62]], blend = 3.0 }
"""
LATE_PARTNER_CELL = """
[schedule]
clearance = 1.0
[robot1]
base = [0.0, 0.0]
links = [37.0, 25.0]
elbow = -1
velocity_limit = [1.365, 7.803]
acceleration_limit = [18.977, 6.498]
path = { type = "polyline", points = [[-12.84, 45.05], [29.0, 32.76], [13.5, 24.06]], blend = 3.0 }
[robot2]
base = [68.55, -2.44]
links = [37.0, 25.0]
radius = 1.0
elbow = 1
velocity_limit = [3.325, 5.868]
acceleration_limit = [5.127, 13.205]
path = { type = "polyline", points = [[78.82, 33.17], [43.35, 29.02], [51.76, 36.23]], blend = 0.5 }
"""


@pytest.mark.slow
@pytest.mark.parametrize("text", [ARRIVAL_CELL, LATE_PARTNER_CELL], ids=["arrival", "late-partner"])
def test_fuzzed_handshake_plans_replay_within_the_limits_under_every_fault(text):
    """Arrival: the table the runs steer by had robot 1 arrived (within 1e-9 of s = 1) and the plan itself 1.1e-9
    short, so the loop ended and, with positions recorded from the plan, the cycle time read inf; arrival is read
    from the steering. Late partner: the stopping curve fell more steeply than the clock could brake within the
    one step before its next check, the arm reached its wait point at 0.19 of its rate and the clamp stopped it
    at 5.8 times its acceleration limit; the ceiling is read one step ahead. Every run ends, within the limits."""
    import tomllib

    from coordchart.chart import parse_scenario
    from coordchart.schedule import solve

    cell = parse_scenario(tomllib.loads(text), name="fuzzed")
    planned = solve(cell, handshake_plan=True)
    motion = planned.best.motion
    runs = replay(cell, motion, every_kind_of_fault(motion.duration), handshakes(planned.chart, motion))
    assert np.all(np.isfinite(runs.cycle_time)) and np.all(runs.s[-1] == 1.0)
    for run in range(runs.s.shape[1]):
        assert finite_difference_ratios(cell, runs.trajectory(cell, run)).max() <= 1.0


@pytest.mark.slow
@pytest.mark.parametrize("text", [GRAZING_CELL, CORNER_CELL], ids=["grazing", "corner"])
def test_fuzzed_cells_get_safe_handshakes_and_a_verified_handshake_plan(text):
    """The side of each obstacle is voted by its cells (one column read through the padding picked the wrong arm
    on the grazing cell, and the arms collided at -13); the plan's stopping curves stay below what its clocks can
    brake (with both at one share the corner cell reached its wait point still moving)."""
    import tomllib

    from coordchart.chart import parse_scenario
    from coordchart.schedule import solve

    cell = parse_scenario(tomllib.loads(text), name="fuzzed")
    result = solve(cell)
    conditions = handshakes(result.chart, result.best.motion)
    faults = Faults.random(np.random.default_rng(11), 20, result.duration)
    runs = replay(cell, result.best.motion, faults, conditions)
    assert runs.min_clearance.min() >= cell.clearance and np.all(np.isfinite(runs.cycle_time))
    planned = solve(cell, handshake_plan=True)
    assert planned.verification.passed and planned.duration >= result.duration


@pytest.mark.parametrize(
    "fault", [["--delay", "robot2:1e300"], ["--pause", "robot1:0.4:1e6"], ["--slow", "robot2:1e-300"]]
)
def test_replay_faults_beyond_the_row_cap_are_refused_before_solving(tmp_path, capsys, monkeypatch, fault):
    import coordchart.schedule.pipeline.solve as pipeline
    from coordchart.chart import bundled_scenario_path
    from coordchart.schedule.cli.main import main

    def never(*args, **kwargs):
        raise AssertionError("solve() ran although the faults are beyond the cap")

    monkeypatch.setattr(pipeline, "solve", never)
    assert main(["replay", str(bundled_scenario_path("transit_a")), "--out", str(tmp_path / "out"), *fault]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "rows of 0.001 s a replay may take" in err
    assert not (tmp_path / "out").exists()


def test_a_replay_with_handshakes_says_where_the_time_went(tmp_path, capsys):
    """A late leader makes the follower brake toward its wait points without standing still: that is slowed time."""
    from coordchart.chart import bundled_scenario_path
    from coordchart.schedule.cli.main import main

    path = str(bundled_scenario_path("transit_a"))
    assert main(["replay", path, "--out", str(tmp_path), "--delay", "robot1:0.05", "--handshakes"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert not summary["collided"] and summary["handshakes"] > 0
    follower = summary["robots"][1]
    assert follower["late"] > 0.1 and follower["late"] == pytest.approx(follower["waits"] + follower["slowed"])
    assert summary["cycle_time"] == pytest.approx(max(arm["arrival"] for arm in summary["robots"]), abs=2e-3)
