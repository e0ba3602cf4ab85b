"""Each arm's own jerk-limited optimum (the anchor of what a jerk limit costs) and the jerk-limited baselines."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from coordchart.schedule import solve
from coordchart.schedule.planning.jerk import segment
from coordchart.schedule.planning.jerk.arms import ArmJerkLaw, _feasible, arm_jerk_law
from coordchart.schedule.planning.jerk.plan import JERK_BASELINES
from coordchart.schedule.planning.jerk.segment import Limits, SegmentNlp, scenario_limits
from coordchart.schedule.timing.arms import arm_law
from hypothesis import given, settings
from hypothesis import strategies as st
from support.cells import scenario

#: Sample step of the independent checks, s.
STEP = 1e-4


@functools.cache
def own_law(name: str, arm: int) -> ArmJerkLaw:
    return arm_jerk_law(scenario(name), arm)


def arm_limits(name: str, arm: int) -> Limits:
    every = scenario_limits(scenario(name))
    joints = slice(2 * arm, 2 * arm + 2)
    return Limits(every.velocity[joints], every.acceleration[joints], every.jerk[joints])


@pytest.mark.parametrize("arm", [0, 1])
def test_an_arm_alone_keeps_every_limit_by_differences_of_its_positions(arm):
    """Independent of the law's own derivatives: divided differences of ``q(t)`` sampled every 0.1 ms.

    The k-th divided difference is a mean of the k-th derivative over k steps, so each stays within its limit;
    the jerk's allows the positions' rounding (8e-12 rad / STEP^3)."""
    law, limits = own_law("transit_c", arm), arm_limits("transit_c", arm)
    t = np.append(np.arange(0.0, law.end, STEP), law.end + np.arange(1, 4) * STEP)
    q = scenario("transit_c").robots[arm].positions(law.evaluate(t)[0])
    assert np.all(np.abs(np.diff(q, axis=0)) / STEP <= limits.velocity * (1 + 1e-9))
    assert np.all(np.abs(np.diff(q, 2, axis=0)) / STEP**2 <= limits.acceleration * (1 + 1e-6))
    assert np.all(np.abs(np.diff(q, 3, axis=0)) / STEP**3 <= limits.jerk + 8e-12 / STEP**3)


@pytest.mark.parametrize("arm", [0, 1])
def test_a_jerk_limit_costs_an_arm_alone_time(arm):
    assert own_law("transit_c", arm).duration > arm_law(scenario("transit_c"), arm).duration


def test_an_arms_jerk_limited_optimum_is_converged_to_a_tenth_of_a_per_cent():
    """The whole path of transit_c's robot 1 is one segment (it has no path joints): solved again on 528 steps,
    four to eight times its own, from the ramp rather than a coarser solution, its duration moves by less than
    0.1 %."""
    robot, limits = scenario("transit_c").robots[0], arm_limits("transit_c", 0)

    def geometry(s):
        return robot.evaluate_with_third(s)[1:]

    assert robot.path.joints.size == 0
    finer, _ = _feasible(geometry, 0.0, 1.0, limits, 528)
    assert abs(own_law("transit_c", 0).duration - finer.end) <= 1e-3 * finer.end


@settings(max_examples=60, deadline=None)
@given(st.floats(min_value=0.0, max_value=1.0), st.floats(min_value=0.0, max_value=0.5))
def test_the_time_an_arm_reaches_a_position_inverts_its_law(x, delay):
    law = own_law("transit_c", 1).delayed(delay)
    t = law.time_at(x)
    assert law.start <= t <= law.end
    assert law.evaluate(np.array([t]))[0][0] == pytest.approx(x, abs=1e-9)
    earlier = max(t - 1e-7, law.start)
    assert law.evaluate(np.array([earlier]))[0][0] <= x + 1e-12


@pytest.fixture(scope="module")
def smoothed():
    return solve(scenario("transit_c"), smooth=True)


def test_the_jerk_limited_schedule_is_never_slower_than_a_jerk_limited_baseline(smoothed):
    jerk = smoothed.jerk
    assert set(jerk.baselines) == set(JERK_BASELINES)
    verified = [t for t in jerk.baselines.values() if t is not None]
    assert verified, "no jerk-limited baseline verified on transit_c"
    assert jerk.candidate.duration <= min(verified)


def test_the_anchors_are_reported_and_bound_the_jerk_limited_schedule(smoothed):
    block = smoothed.jerk.as_dict()
    anchors = block["robot_optimal_durations"]
    assert len(anchors) == 2
    assert all(a > t for a, t in zip(anchors, smoothed.robot_durations, strict=True))
    assert block["duration"] >= max(anchors)
    assert set(block["baselines"]) == set(JERK_BASELINES)


def _transit_c_segment(arm: int, steps: int, **options) -> SegmentNlp:
    robot = scenario("transit_c").robots[arm]

    def geometry(s):
        return robot.evaluate_with_third(s)[1:]

    return SegmentNlp(geometry, 0.0, 1.0, arm_limits("transit_c", arm), steps, **options)


@pytest.mark.parametrize("tightened", [False, True])
def test_a_step_ends_velocity_and_acceleration_rows_are_the_next_steps_start_rows(monkeypatch, tightened):
    """Imposed once (with the lesser of two steps' shares) or twice (each with its own step's), the rows at the
    knots give the same law: those left out are copies. ``tightened``: the shares differ from step to step, as
    after a tightening round."""
    shares = np.where(np.arange(60) % 2 == 0, 0.6, 0.995) if tightened else 0.995
    # Both solved to IPOPT's default tolerance: the two formulations, not the solver's stopping point, are compared.
    monkeypatch.setattr(segment, "NLP_TOLERANCE", 1e-8)
    segment._segment_solver.cache_clear()
    once = _transit_c_segment(1, 60, share=shares).solve()[0]
    kept = segment.kept_rows(60, 2, segment.SITE_SHARES)

    def own_step_shares(share, n, dof, sites):
        per_step = np.broadcast_to(np.asarray(share, dtype=float), (n,))
        return np.repeat(np.tile(per_step, (len(sites), 1))[:, :, None], 3 * dof, axis=2)

    monkeypatch.setattr(segment, "kept_rows", lambda n, dof, sites: np.ones_like(kept))
    monkeypatch.setattr(segment, "row_shares", own_step_shares)
    segment._segment_solver.cache_clear()
    try:
        twice = _transit_c_segment(1, 60, share=shares).solve()[0]
    finally:
        segment._segment_solver.cache_clear()
    assert int(kept.size - kept.sum()) == 60 * 4  # both joints' velocity and acceleration at 60 step ends
    assert abs(once.end - twice.end) <= 1e-7 * twice.end


def test_started_from_a_coarser_solution_a_segment_reaches_the_law_it_reaches_from_the_ramp():
    coarse = _transit_c_segment(0, 60).solve_spline()[0]
    from_ramp = _transit_c_segment(0, 120).solve()[0]
    from_coarse = _transit_c_segment(0, 120, guess=coarse).solve()[0]
    assert abs(from_coarse.end - from_ramp.end) <= 1e-6 * from_ramp.end
