"""Zero safe distance (line links, no clearance): the chart finishes and crossings of the links are collisions."""

from __future__ import annotations

import itertools
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from coordchart.chart import build_chart, bundled_scenario_path, parse_scenario
from coordchart.chart.geometry import point_segment_distance, signed_segment_distance
from coordchart.errors import ScenarioError
from coordchart.schedule.checking.verify import link_surface_distance
from coordchart.schedule.cli.main import main
from hypothesis import example, given, settings
from hypothesis import strategies as st
from support.cells import INDEPENDENT_CHECK, ROOT, scenario_data, toml_text

#: Only a guard against a hang: a chart of 401 columns takes well under a second.
GUARD_SECONDS = 120


def line_links(name: str):
    """A bundled scenario with radius 0 on both robots and clearance 0."""
    data = scenario_data(name)
    data.setdefault("schedule", {})["clearance"] = 0.0
    for robot in ("robot1", "robot2"):
        data[robot]["radius"] = 0.0
    return parse_scenario(data, name=f"{name}_line_links")


def line_links_toml(name: str, folder: Path) -> Path:
    """The same variant as a scenario file in ``folder``."""
    text = bundled_scenario_path(name).read_text()
    text = re.sub(r"^radius = .*$", "radius = 0.0", text, flags=re.MULTILINE)
    text = re.sub(r"^clearance = .*$", "clearance = 0.0", text, flags=re.MULTILINE)
    path = folder / f"{name}_line_links.toml"
    path.write_text(text)
    return path


def link_ends(arm, q: np.ndarray) -> list[np.ndarray]:
    """Base, elbow and tip of an arm for joint rows ``q`` (n, 2), by the convention of SCENARIO.md."""
    base = np.broadcast_to(np.asarray(arm.base, dtype=float), q.shape)
    a1 = arm.heading + q[:, 0]
    elbow = base + arm.links[0] * np.column_stack([np.sin(a1), np.cos(a1)])
    tip = elbow + arm.links[1] * np.column_stack([np.sin(a1 + q[:, 1]), np.cos(a1 + q[:, 1])])
    return [base, elbow, tip]


def links_cross(sc, q: np.ndarray) -> np.ndarray:
    """Whether a link centre line of robot 1 properly crosses one of robot 2 (orientation test), rows (n,)."""

    one, two = (link_ends(arm, q[:, 2 * i : 2 * i + 2]) for i, arm in enumerate(sc.arms))
    crossing = np.zeros(len(q), dtype=bool)
    for (a, b), (c, d) in itertools.product(itertools.pairwise(one), itertools.pairwise(two)):
        crossing |= cross_properly(a, b, c, d)
    return crossing


def cross_properly(a, b, c, d) -> np.ndarray:
    """Whether segments [a, b] and [c, d] (ends shape (..., 2)) cross at one inner point of both."""

    def side(p, s, e):
        return np.sign((e - s)[..., 0] * (p - s)[..., 1] - (e - s)[..., 1] * (p - s)[..., 0])

    return (side(c, a, b) * side(d, a, b) < 0) & (side(a, c, d) * side(b, c, d) < 0)


def collide(sc, s1: float, s2: np.ndarray) -> np.ndarray:
    """The contract's collision test at (s1, s2), on closest points and orientations (not the chart's code)."""
    q1 = sc.robots[0].positions([s1])[0]
    q = np.column_stack([np.broadcast_to(q1, (len(s2), 2)), sc.robots[1].positions(s2)])
    return (link_surface_distance(sc, q) < sc.clearance) | links_cross(sc, q)


def independent_intervals(sc, s1: float, samples: int = 4001) -> np.ndarray:
    """Collision intervals of one column by dense sampling plus bisection of :func:`collide`."""
    s2 = np.linspace(0.0, 1.0, samples)
    inside = collide(sc, s1, s2)
    edges = [0.0] if inside[0] else []
    for k in np.flatnonzero(inside[:-1] != inside[1:]):
        lo, hi = s2[k], s2[k + 1]
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if collide(sc, s1, np.array([mid]))[0] == inside[k] else (lo, mid)
        edges.append(0.5 * (lo + hi))
    if len(edges) % 2:
        edges.append(1.0)
    return np.asarray(edges).reshape(-1, 2)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["transit_a", "swap_b"])
def test_line_link_chart_agrees_with_independent_crossings(name):
    sc = line_links(name)
    assert sc.safe_distance == 0.0
    chart = build_chart(sc)
    assert not chart.is_free()
    for k in range(0, chart.columns, 8):
        ours, theirs = chart.intervals[k], independent_intervals(sc, float(chart.s1[k]))
        assert ours.shape == theirs.shape, f"column {k}: {ours} vs {theirs}"
        assert np.abs(ours - theirs).max(initial=0.0) < 1e-6


@pytest.mark.parametrize("name", ["transit_a", "swap_b"])
def test_line_link_chart_command_finishes(tmp_path, name):
    """`coordchart chart` on the file with radius 0 and clearance 0, in a subprocess guarded against a hang."""
    path = line_links_toml(name, tmp_path)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    command = [sys.executable, "-m", "coordchart"]
    args = ["chart", str(path), "--out", str(tmp_path / "out"), "--no-figures"]
    done = subprocess.run(command + args, env=env, capture_output=True, text=True, timeout=GUARD_SECONDS)
    assert done.returncode == 0, done.stderr
    document = json.loads((tmp_path / "out" / "chart.json").read_text())
    assert len(document["intervals"]) == 401
    assert any(document["intervals"])


@pytest.mark.parametrize("name", ["transit_a", "swap_b"])
def test_margin_is_negative_exactly_where_line_links_cross(name):
    sc = line_links(name)
    s1, s2 = (v.ravel() for v in np.meshgrid(np.linspace(0, 1, 61), np.linspace(0, 1, 61)))
    slack = sc.slack(s1, s2)
    q = np.column_stack([sc.robots[0].positions(s1), sc.robots[1].positions(s2)])
    crossing = links_cross(sc, q)
    assert crossing.any() and not crossing.all()
    assert np.array_equal(slack < 0.0, crossing)
    # Outside the crossings it is the plain distance of the centre lines.
    assert np.allclose(np.maximum(slack, 0.0), link_surface_distance(sc, q), atol=1e-9)


def two_arm_data(base2: list[float], elbow2: int = -1) -> dict:
    """Line links, no clearance; robot 2 (base ``base2``) works below robot 1."""
    limits = {"velocity_limit": [2.0, 3.0], "acceleration_limit": [8.0, 12.0]}
    return {
        "robot1": {
            "base": [0.0, 0.0],
            "links": [37.0, 25.0],
            "path": {"type": "line", "start": [40.0, 20.0], "end": [-24.0, 27.0]},
            **limits,
        },
        "robot2": {
            "base": base2,
            "links": [30.0, 25.0],
            "elbow": elbow2,
            "path": {"type": "line", "start": [30.0, -20.0], "end": [-30.0, -25.0]},
            **limits,
        },
    }


def test_a_base_on_the_other_arms_link_blocks_that_column_only():
    """Robot 1 starts with its link 2 over robot 2's base: the gap is 0 all along column 0, not after."""
    sc = parse_scenario(two_arm_data([0.0, 0.0]))
    (_, elbow), (_, tip) = sc.arms[0].link_segments(sc.robots[0].positions([0.0]))
    base2 = [float(v) for v in 0.5 * (elbow[0] + tip[0])]
    data = two_arm_data(base2, elbow2=1)
    x, y = base2
    data["robot2"]["path"] = {"type": "line", "start": [x + 30.0, y + 10.0], "end": [x + 10.0, y + 35.0]}
    chart = build_chart(parse_scenario(data), columns=41)
    assert np.array_equal(chart.intervals[0], [[0.0, 1.0]])
    assert not np.array_equal(chart.intervals[1], [[0.0, 1.0]])


def test_arms_sharing_a_base_point_are_blocked_everywhere_quickly():
    """Both links 1 touch at the shared base for every (s1, s2): the gap is 0 over the whole chart."""
    sc = parse_scenario(two_arm_data([0.0, 0.0]))
    chart = build_chart(sc, columns=41)
    assert all(np.array_equal(column, [[0.0, 1.0]]) for column in chart.intervals)


def test_a_start_where_line_links_cross_is_refused():
    with pytest.raises(ScenarioError, match=r"collide at the start .* their link surfaces overlap by [0-9.]+,"):
        parse_scenario(two_arm_data([0.0, 0.0], elbow2=1))


def test_crossing_segments_are_negative_by_their_penetration_depth():
    a, b = np.array([-1.0, 0.0]), np.array([3.0, 0.0])
    c, d = np.array([0.0, -0.5]), np.array([0.0, 2.0])
    assert signed_segment_distance(a, b, c, d) == pytest.approx(-0.5)
    right, up = np.array([5.0, 0.0]), np.array([0.0, 0.5])
    assert signed_segment_distance(a, b, c + right, d + right) == pytest.approx(2.0)
    assert signed_segment_distance(a, b, c + up, d + up) == 0.0


coordinate = st.floats(-10.0, 10.0, allow_nan=False)
segment = st.tuples(coordinate, coordinate, coordinate, coordinate).map(lambda v: np.reshape(v, (2, 2)))


@settings(max_examples=200, deadline=None)
@given(segment, segment, st.tuples(coordinate, coordinate))
# A crossing whose orientations' product underflows to zero: it is still a crossing.
@example(np.array([[0.0, 0.0], [0.0, 2.74e-113]]), np.array([[7.91e-103, 0.0], [-1.0, 2.74e-113]]), (0.0, 0.0))
def test_signed_separation_is_the_distance_or_minus_the_depth_and_lipschitz(one, two, shift):
    (a, b), (c, d) = one, two
    value = float(signed_segment_distance(a, b, c, d))
    distance = min(float(point_segment_distance(p, s, e)) for p, s, e in ((a, c, d), (b, c, d), (c, a, b), (d, a, b)))
    assert (value < 0.0) == bool(cross_properly(a, b, c, d))
    if value >= 0.0:
        assert value == pytest.approx(distance, abs=1e-9)
    # Moving one segment by a vector changes the value by no more than its length.
    move = np.asarray(shift) * 0.1
    moved = float(signed_segment_distance(a + move, b + move, c, d))
    assert abs(moved - value) <= np.hypot(*move) + 1e-9


@settings(max_examples=200, deadline=None)
@given(segment, segment)
def test_the_separation_of_disjoint_segments_is_their_least_sampled_distance(one, two):
    """Against every pair of 201 points along each segment: never above the closest pair, and below it by no
    more than the sampling can miss (half a sample step on each segment)."""
    (a, b), (c, d) = one, two
    value = float(signed_segment_distance(a, b, c, d))
    if value < 0.0:
        return  # crossing: minus the depth, checked above
    shares = np.linspace(0.0, 1.0, 201)[:, None]
    on_one, on_two = a + shares * (b - a), c + shares * (d - c)
    sampled = np.hypot(*(on_one[:, None, :] - on_two[None, :, :]).transpose(2, 0, 1)).min()
    step = (np.hypot(*(b - a)) + np.hypot(*(d - c))) / 200.0
    assert value <= sampled + 1e-9
    assert value >= sampled - step / 2.0 - 1e-9


@pytest.mark.parametrize("end", ["start", "goal"])
@pytest.mark.parametrize("apart", [0.0, 1e-9, 1e-4])
def test_tips_touching_at_rest_are_no_coordination(tmp_path, capsys, end, apart):
    """A fuzzer's find: line links whose tips (nearly) touch at the start or goal. No schedule can keep the
    standoff a returned one keeps there, so it is exit 3 with one sentence and no file, not a failed planning."""
    meet = [30.0, 30.0]
    limits = {"radius": 0.0, "velocity_limit": [2.0, 2.0], "acceleration_limit": [10.0, 10.0]}
    data = {
        "schedule": {"clearance": 0.0},
        "robot1": {"base": [0.0, 0.0], "links": [36.0, 25.0], "elbow": 1, **limits},
        "robot2": {"base": [60.0, 0.0], "links": [36.0, 25.0], "elbow": -1, **limits},
    }
    for robot, other in (("robot1", [10.0, 40.0]), ("robot2", [50.0, 40.0])):
        here = [meet[0] + (apart if robot == "robot2" else 0.0), meet[1]]
        ends = (here, other) if end == "start" else (other, here)
        data[robot]["path"] = {"type": "line", "start": ends[0], "end": ends[1]}
    sc = parse_scenario(data)
    s = 0.0 if end == "start" else 1.0
    assert float(sc.slack(s, s)) == pytest.approx(apart, abs=1e-12)
    path = tmp_path / "touch.toml"
    path.write_text(toml_text(data))
    assert main(["solve", str(path), "--out", str(tmp_path / "out"), "--no-figures"]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"at the {end}" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


@pytest.mark.slow
def test_line_link_solve_finishes_and_passes_the_independent_check(tmp_path):
    """`coordchart solve` with radius 0 and clearance 0: it used to hang, certifying a stretch where the links
    cross (gap 0) by halving its steps 24 times over; now such a sample refutes and certification has a budget."""
    path = line_links_toml("transit_a", tmp_path)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    command = [sys.executable, "-m", "coordchart"]
    args = ["solve", str(path), "--out", str(out), "--no-figures"]
    done = subprocess.run(command + args, env=env, capture_output=True, text=True, timeout=GUARD_SECONDS)
    assert done.returncode == 0, done.stderr
    audit = [sys.executable, str(INDEPENDENT_CHECK), str(path), str(out)]
    checked = subprocess.run(audit, env=env, capture_output=True, text=True, timeout=GUARD_SECONDS)
    assert checked.returncode == 0, checked.stdout
