"""Virtual obstacles: the seed's five cases and Theorems 1-3 against direct geometry."""

from __future__ import annotations

import numpy as np
import pytest
from coordchart.chart import (
    Arm,
    VirtualObstacle,
    point_case,
    point_obstacle,
    point_virtual_obstacle,
    polygon_obstacle,
    segment_obstacle,
)
from coordchart.chart.geometry import point_segment_distance
from coordchart.chart.virtual import link1_tips, link2_tips
from hypothesis import given, settings
from hypothesis import strategies as st


def polar(r: float, degrees: float) -> np.ndarray:
    """The seed's (r_p, theta_p): clockwise from +y."""
    theta = np.radians(degrees)
    return r * np.array([np.sin(theta), np.cos(theta)])


def touches(arm: Arm, tip: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Direct geometry: distance from p to the arm's links placed by IK at ``tip``."""
    (base, elbow), (_, end) = arm.link_segments(arm.inverse(tip))
    return np.minimum(point_segment_distance(p, base, elbow), point_segment_distance(p, elbow, end))


@pytest.mark.parametrize(
    ("r_p", "case", "curves"),
    [(0.0, 1, 0), (5.29, 2, 1), (28.0, 3, 2), (45.0, 4, 1), (61.0, 5, 0)],
)
def test_five_cases_at_the_seed_examples(seed_arm, r_p, case, curves):
    p = polar(r_p, 45.0)
    vo = point_virtual_obstacle(seed_arm, p)
    assert point_case(seed_arm, p) == case
    assert len(vo.curves) == curves
    assert vo.everywhere == (case == 1)


@pytest.mark.parametrize("r_p", [5.29, 28.0, 45.0])
@pytest.mark.parametrize("elbow", [-1, 1])
def test_every_point_of_v_p_puts_a_link_on_p(r_p, elbow):
    """Theorem 1, one way: X in V(p) (explicit form) => the arm at X touches p."""
    arm = Arm("r", (0.0, 0.0), (37.0, 23.0), elbow=elbow)
    p = polar(r_p, 45.0)
    for curve in point_virtual_obstacle(arm, p).curves:
        assert touches(arm, curve, p).max() < 1e-9


def test_case_2_is_the_half_circle_of_eq_4(seed_arm):
    p = polar(5.29, 45.0)
    (curve,) = point_virtual_obstacle(seed_arm, p).curves
    centre = 37.0 * np.array([np.sin(np.pi / 4), np.cos(np.pi / 4)])
    assert np.allclose(np.hypot(*(curve - centre).T), 23.0)
    # The seed's side condition x - y tan(theta_p) <= 0 (elbow branch theta2 in [-pi, 0]).
    assert np.all(curve[:, 0] - curve[:, 1] * np.tan(np.pi / 4) <= 1e-9)


@settings(max_examples=300, deadline=None)
@given(
    theta1=st.floats(-np.pi, np.pi),
    theta2=st.floats(-np.pi + 0.01, -0.01),
    where=st.floats(0.0, 1.0),
    link=st.sampled_from([0, 1]),
)
def test_every_arm_touching_p_has_its_tip_on_v_p(theta1, theta2, where, link):
    """Theorem 1, other way: a configuration with p on a link has its tip on V(p)'s explicit form.

    The explicit form is evaluated at the configuration's own parameter (theta2 on the half circle, the
    elbow-to-p distance on the link-2 curve), so no sampling stands between the two.
    """
    arm = Arm("robot", (0.0, 0.0), (37.0, 23.0))
    q = np.array([theta1, theta2])
    (base, elbow), (_, tip) = arm.link_segments(q)
    start, end = (base, elbow) if link == 0 else (elbow, tip)
    p = start + where * (end - start)
    if np.hypot(*p) < 1e-6:
        return
    assert point_case(arm, p) in (2, 3, 4)
    lam = float(np.hypot(*(p - elbow)))
    if link == 0 or lam < 1e-9:  # p at the elbow is on link 1 too
        predicted, tolerance = link1_tips(arm, p, np.array(theta2)), 1e-9
    else:
        # Link 2's direction is (p - elbow) / lam: rounding in p costs about eps * l1 * l2 / lam at the tip.
        predicted, tolerance = link2_tips(arm, p, np.array(lam)), 1e-9 + 1e-13 * 37.0 * 23.0 / lam
    assert np.hypot(*(predicted - tip)) < tolerance


def test_sampled_v_p_passes_near_every_touching_tip():
    """The sampled curves of V(p) come within 0.1 cm of tips of random touching configurations."""
    arm = Arm("robot", (0.0, 0.0), (37.0, 23.0))
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-np.pi + 0.05, -0.05)])
        (base, elbow), (_, tip) = arm.link_segments(q)
        link, where = rng.integers(2), rng.uniform(0.05, 1.0)
        p = (base + where * (elbow - base)) if link == 0 else (elbow + where * (tip - elbow))
        curves = point_virtual_obstacle(arm, p, samples=4001).curves
        assert min(np.hypot(*(c - tip).T).min() for c in curves) < 0.1


def test_line_obstacle_y29_matches_direct_geometry(seed_arm):
    """Seed Fig. 6: a straight line at y = 29 cm; membership against direct segment crossing."""
    obstacle = segment_obstacle([-70.0, 29.0], [70.0, 29.0])
    vo = VirtualObstacle(seed_arm, obstacle)
    rng = np.random.default_rng(4)
    r = rng.uniform(14.5, 59.5, 4000)
    angle = rng.uniform(-np.pi, np.pi, 4000)
    tips = np.column_stack([r * np.sin(angle), r * np.cos(angle)])
    elbow, tip = seed_arm.forward(seed_arm.inverse(tips))
    ys = np.stack([np.zeros(len(tips)), elbow[:, 1], tip[:, 1]], axis=1)
    crosses = (ys.max(axis=1) >= 29.0) & (ys.min(axis=1) <= 29.0)
    assert np.array_equal(vo.contains(tips), crosses)


def test_polygon_virtual_obstacle_union_of_boundary_points(seed_arm):
    """Theorems 2-3: V(A) of a polygon is swept by V(p) of its boundary points."""
    square = polygon_obstacle([[10.0, 30.0], [20.0, 30.0], [20.0, 40.0], [10.0, 40.0]])
    vo = VirtualObstacle(seed_arm, square)
    curves = np.concatenate(vo.boundary_curves(samples=200, points_per_curve=80))
    assert vo.contains(curves).mean() > 0.999  # points of V(B) are in V(A) (touching counts)
    rng = np.random.default_rng(1)
    r = rng.uniform(15, 59, 3000)
    angle = rng.uniform(-np.pi, np.pi, 3000)
    tips = np.column_stack([r * np.sin(angle), r * np.cos(angle)])
    inside = vo.contains(tips)
    # Direct geometry: a link meets the filled square iff it crosses its boundary (the base is outside).
    (base, elbow), (_, tip) = seed_arm.link_segments(seed_arm.inverse(tips))
    dense = np.linspace(0, 1, 400)[:, None, None]
    points = np.concatenate([base + dense * (elbow - base), elbow + dense * (tip - elbow)])
    in_square = ((points[..., 0] >= 10) & (points[..., 0] <= 20) & (points[..., 1] >= 30) & (points[..., 1] <= 40)).any(
        axis=0
    )
    assert np.mean(inside == in_square) > 0.995
    assert inside.any() and (~inside).any()


def test_point_obstacle_virtual_obstacle_membership_is_thin(seed_arm):
    vo = VirtualObstacle(seed_arm, point_obstacle(polar(28.0, 45.0)))
    (curve1, curve2) = point_virtual_obstacle(seed_arm, polar(28.0, 45.0)).curves
    assert vo.contains(curve1).all() and vo.contains(curve2).all()
    assert not vo.contains(np.array([[0.0, 50.0]])).any()
