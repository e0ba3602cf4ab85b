"""Hostile scenario input: one sentence naming robot, key and value, never a traceback, a hang or a blow-up."""

from __future__ import annotations

import numpy as np
import pytest

from chart import line_path, parse_scenario, polyline_path
from tests.conftest import scenario_data

LINE = ([41.14, 20.66], [-24.36, 26.69])  # robot 1's designated line in transit_a


def test_collinear_polyline_points_merge_into_one_line_piece():
    """10,000 points on a line: one piece and no joints, so the time law has a line's grid, not 10,000 joints."""
    points = np.linspace(*LINE, 10_000)
    path = polyline_path(points)
    line = line_path(*LINE)
    assert len(path.pieces) == 1 and path.joints.size == 0 and path.corners == ()
    s = np.linspace(0.0, 1.0, 1001)
    assert np.abs(path.points(s) - line.points(s)).max() < 1e-9
    data = scenario_data("transit_a")
    data["robot1"]["path"] = {"type": "polyline", "points": points.tolist()}
    assert len(parse_scenario(data).robots[0].path.pieces) == 1


def test_collinear_points_keep_the_corners_between_them():
    points = [[-20.0, 30.0], [0.0, 30.0], [10.0, 30.0], [10.0, 40.0], [10.0, 45.0]]
    path = polyline_path(points)
    assert len(path.pieces) == 2 and len(path.corners) == 1
    assert np.allclose(path.points(np.array(path.corners)), [[10.0, 30.0]])


def test_a_blend_need_only_fit_on_the_straight_stretch_between_corners():
    """A collinear point 1 before the corner is no corner: the blend's tangent length 2 fits on the 10 before it."""
    path = polyline_path([[0.0, 30.0], [9.0, 30.0], [10.0, 30.0], [10.0, 40.0]], blend=2.0)
    assert len(path.pieces) == 3
    with pytest.raises(ValueError, match="from point 2 to point 3"):
        polyline_path([[0.0, 30.0], [9.0, 30.0], [10.0, 30.0], [10.0, 31.0]], blend=2.0)


def test_nearly_collinear_points_do_not_bend_a_merged_piece_away_from_them():
    """Turns just below the collinear threshold add up to a curve; the path still passes through every point."""
    heading = np.arange(2_000) * 0.9e-9
    steps = 0.01 * np.column_stack([np.cos(heading), np.sin(heading)])
    points = np.array([0.0, 30.0]) + np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
    path = polyline_path(points)
    assert path.corners == () and len(path.pieces) < len(points) - 1
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
    assert np.abs(path.points(along / along[-1]) - points).max() < 1e-9
