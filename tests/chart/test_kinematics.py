"""Arm model and designated paths: round trips, derivatives, arc length, corners."""

from __future__ import annotations

import numpy as np
import pytest
from coordchart.chart import Arm, JointPath, arc_path, line_path, polyline_path
from coordchart.chart.arm import wrap_angle
from hypothesis import given, settings
from hypothesis import strategies as st

angles = st.floats(-np.pi + 1e-3, np.pi, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    theta1=angles,
    theta2=st.floats(0.05, np.pi - 0.05),
    elbow=st.sampled_from([-1, 1]),
    heading=angles,
    l2=st.floats(5.0, 60.0),
)
def test_inverse_undoes_forward_on_the_elbow_branch(theta1, theta2, elbow, heading, l2):
    arm = Arm("r", (3.0, -2.0), (37.0, l2), heading=heading, elbow=elbow)
    q = np.array([theta1, elbow * theta2])
    _, tip = arm.forward(q)
    q_back = arm.inverse(tip)
    assert np.allclose(wrap_angle(q_back - q), 0.0, atol=1e-7)
    assert np.allclose(arm.forward(q_back)[1], tip, atol=1e-9)


def test_angles_are_clockwise_from_plus_y(seed_arm):
    elbow, tip = seed_arm.forward(np.array([np.pi / 2, 0.0]))
    assert np.allclose(elbow, [37.0, 0.0]) and np.allclose(tip, [60.0, 0.0])
    _, tip = seed_arm.forward(np.array([0.0, -np.pi / 2]))
    assert np.allclose(tip, [-23.0, 37.0])  # theta2 < 0 turns link 2 counter-clockwise


def test_jacobian_matches_finite_differences(seed_arm):
    q = np.array([0.3, -1.1])
    h = 1e-6
    numeric = np.column_stack(
        [(seed_arm.forward(q + h * e)[1] - seed_arm.forward(q - h * e)[1]) / (2 * h) for e in np.eye(2)]
    )
    assert np.allclose(seed_arm.jacobian(q), numeric, atol=1e-6)


PATHS = {
    "line": line_path([-20.0, 40.0], [42.0, 22.0]),
    "arc": arc_path([34.93, 24.25], [10.95, 25.82], [-11.99, 33.01]),
    "blended": polyline_path([[-14.14, 29.99], [26.96, 37.17], [10.66, 20.73]], blend=3.0),
    "sharp": polyline_path([[-17.02, 43.89], [26.29, 33.81], [14.95, 26.35]], blend=0.0),
}


@pytest.mark.parametrize("name", PATHS)
def test_s_is_normalized_arc_length(name):
    path = PATHS[name]
    s = np.unique(np.concatenate([np.linspace(0.0, 1.0, 20001), path.corners]))
    pts = path.points(s)
    assert np.hypot(*np.diff(pts, axis=0).T).sum() == pytest.approx(path.length, rel=1e-6)
    _, dp, _ = path.evaluate(s)
    assert np.allclose(np.hypot(dp[:, 0], dp[:, 1]), path.length)


@pytest.mark.parametrize("name", PATHS)
def test_joint_path_derivatives_match_finite_differences(name):
    joint_path = JointPath(Arm("r", (0.0, 0.0), (37.0, 25.0)), PATHS[name])
    s = np.linspace(0.02, 0.98, 97)
    s = s[
        np.min(
            np.abs(s[:, None] - np.array([*joint_path.path.joints, *joint_path.corners])[None, :]), axis=1, initial=1.0
        )
        > 1e-3
    ]
    _, dq, ddq = joint_path.evaluate(s)
    h = 1e-5
    q_plus, dq_plus, _ = joint_path.evaluate(s + h)
    q_minus, dq_minus, _ = joint_path.evaluate(s - h)
    assert np.allclose((q_plus - q_minus) / (2 * h), dq, atol=1e-5)
    assert np.allclose((dq_plus - dq_minus) / (2 * h), ddq, rtol=1e-4, atol=1e-3)
    # The exact third derivative against central differences of the exact second (error about h^2 q^(5) / 6).
    again, first, second, third = joint_path.evaluate_with_third(s)
    assert np.array_equal(first, dq)
    assert np.array_equal(again, joint_path.evaluate(s)[0]) and np.array_equal(second, ddq)
    third_difference = (joint_path.evaluate(s + h)[2] - joint_path.evaluate(s - h)[2]) / (2 * h)
    assert np.allclose(third_difference, third, rtol=1e-6, atol=1e-7 * np.abs(third).max())


def test_arc_passes_through_its_three_points():
    a, via, c = [34.93, 24.25], [10.95, 25.82], [-11.99, 33.01]
    pts = PATHS["arc"].points(np.linspace(0, 1, 20001))
    for point in (a, via, c):
        assert np.hypot(*(pts - point).T).min() < 1e-2


def test_sharp_corner_is_reported_and_blend_is_tangent():
    sharp, blended = PATHS["sharp"], PATHS["blended"]
    assert len(sharp.corners) == 1 and blended.corners == ()
    corner = sharp.points([sharp.corners[0]])[0]
    assert np.allclose(corner, [26.29, 33.81])
    _, dp, _ = blended.evaluate(np.linspace(0, 1, 5001))
    turn = np.abs(wrap_angle(np.diff(np.arctan2(dp[:, 1], dp[:, 0]))))
    assert turn.max() < 1e-2  # no jump in direction anywhere


def test_collinear_points_are_no_corner():
    path = polyline_path([[0.0, 30.0], [10.0, 30.0], [20.0, 30.0]], blend=0.0)
    assert path.corners == () and path.length == pytest.approx(20.0)


def test_joint_path_is_continuous_across_the_angle_wrap():
    # A path crossing the -y axis behind the base makes theta1 pass +-pi.
    arm = Arm("r", (0.0, 0.0), (37.0, 23.0))
    joint_path = JointPath(arm, line_path([10.0, -40.0], [-10.0, -40.0]))
    q = joint_path.positions(np.linspace(0, 1, 2001))
    assert np.abs(np.diff(q, axis=0)).max() < 0.01
