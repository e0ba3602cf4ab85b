"""Every invalid input is refused with one sentence naming the robot, the key and the value."""

from __future__ import annotations

import pytest
from coordchart.chart import ScenarioError, bundled_scenario_path, load_scenario, parse_scenario
from coordchart.schedule.cli.main import main
from support.cells import scenario_data, variant

BAD = {
    "missing links": ({"robot1__links": None}, r"robot1: key 'links' is missing"),
    "negative link": ({"robot1__links": [37.0, -23.0]}, r"robot1: key 'links' must be positive, got \[37.0, -23.0\]"),
    "wrong type": ({"robot2__base": "here"}, r"robot2: key 'base' must be two finite numbers, got 'here'"),
    "not finite": ({"robot2__radius": float("nan")}, r"robot2: key 'radius' must be a finite number"),
    "negative radius": ({"robot2__radius": -1.0}, r"robot2: key 'radius' must be >= 0.0, got -1.0"),
    "elbow": ({"robot1__elbow": 0}, r"robot1: key 'elbow' must be -1 or \+1, got 0"),
    "elbow bool": ({"robot1__elbow": True}, r"robot1: key 'elbow' must be -1 or \+1, got True"),
    "velocity": ({"robot1__velocity_limit": [0.0, 3.0]}, r"robot1: key 'velocity_limit' must be positive"),
    "acceleration": ({"robot2__acceleration_limit": [1.0]}, r"robot2: key 'acceleration_limit' must be two"),
    "unknown key": ({"robot1__colour": "red"}, r"robot1: unknown key 'colour'"),
    "clearance": ({"schedule__clearance": -0.5}, r"\[schedule\]: key 'clearance' must be >= 0.0, got -0.5"),
    "path type": ({"robot1__path": {"type": "spiral"}}, r"robot1: key 'path.type' must be one of"),
    "zero length": (
        {"robot1__path": {"type": "line", "start": [30.0, 30.0], "end": [30.0, 30.0]}},
        r"robot1: key 'path' has zero length: start and end are both \[30.0, 30.0\]",
    ),
    "collinear arc": (
        {"robot1__path": {"type": "arc", "start": [20.0, 30.0], "via": [25.0, 30.0], "end": [30.0, 30.0]}},
        r"robot1: key 'path' \(arc\) is invalid: the three points of an arc are collinear",
    ),
    "unreachable end": (
        {"robot1__path": {"type": "line", "start": [41.14, 20.66], "end": [90.0, 26.69]}},
        r"robot1: key 'path' leaves the arm's reach at s = ",
    ),
    "unreachable middle": (
        {"robot1__path": {"type": "line", "start": [-20.0, 10.0], "end": [20.0, 10.0]}},
        r"robot1: key 'path' leaves the arm's reach at s = 0\.\d+, point .* is \d.* from the base",
    ),
    "blend does not fit": (
        {"robot2__path": {"type": "polyline", "points": [[68.94, 21.29], [60.0, 27.0], [21.6, 27.02]], "blend": 50.0}},
        r"robot2: key 'path' \(polyline\) is invalid: blend 50.0",
    ),
    "equal points": (
        {"robot2__path": {"type": "polyline", "points": [[68.94, 21.29], [68.94, 21.29], [21.6, 27.02]]}},
        r"robot2: key 'path' \(polyline\) is invalid: points 0 and 1 are equal",
    ),
    "one point": (
        {"robot2__path": {"type": "polyline", "points": [[68.94, 21.29]]}},
        r"robot2: key 'path.points' must be a list of at least 2",
    ),
    "joint limits": (
        {"robot1__joint_limits": [[-0.5, 0.5], [-3.1416, 0.0]]},
        r"robot1: key 'joint_limits' \[-0.5, 0.5\] of joint 1 is violated at s = ",
    ),
    "joint limits shape": ({"robot1__joint_limits": [[1.0, -1.0], [-3.0, 0.0]]}, r"robot1: key 'joint_limits' must be"),
    "start collision": (
        {"robot2__base": [45.0, -2.7], "robot2__path": {"type": "line", "start": [41.0, 22.0], "end": [21.6, 27.02]}},
        r"collide at the start \(s1, s2\) = \(0, 0\)",
    ),
}


@pytest.mark.parametrize("case", BAD)
def test_invalid_scenarios_are_refused_with_a_clear_sentence(case):
    changes, message = BAD[case]
    data = scenario_data("transit_a")
    for dotted, value in changes.items():
        section, key = dotted.split("__")
        if value is None:
            del data[section][key]
        else:
            data[section][key] = value
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(data)


def test_goal_collision_is_refused():
    with pytest.raises(ScenarioError, match=r"collide at the goal \(s1, s2\) = \(1, 1\)"):
        variant(
            "transit_a",
            robot1__path={"type": "line", "start": [41.14, 20.66], "end": [38.0, 20.0]},
            robot2__path={"type": "line", "start": [68.94, 21.29], "end": [40.0, 22.0]},
        )


def test_missing_robot_and_unknown_section():
    data = scenario_data("transit_a")
    del data["robot2"]
    with pytest.raises(ScenarioError, match=r"the scenario: key 'robot2' is missing"):
        parse_scenario(data)
    data = scenario_data("transit_a")
    data["robot3"] = {}
    with pytest.raises(ScenarioError, match=r"more than two robots \(\[robot3\]\).*load_cell"):
        parse_scenario(data)
    data = scenario_data("transit_a")
    data["robots"] = {}
    with pytest.raises(ScenarioError, match=r"unknown section 'robots'"):
        parse_scenario(data)


def test_scenario_error_is_a_value_error():
    assert issubclass(ScenarioError, ValueError)


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot1\nbase = 1")
    with pytest.raises(ScenarioError, match="is not valid TOML"):
        load_scenario(bad)


def test_static_obstacle_on_a_path_is_reported_with_its_s_range():
    data = scenario_data("transit_a")
    data["obstacle"] = [{"type": "disc", "centre": [10.0, 24.0], "radius": 2.0}]
    with pytest.raises(ScenarioError, match=r"robot1: key 'path' hits obstacle 1 \(disc\) for s in \[0\.\d+, 0\.\d+\]"):
        parse_scenario(data)
    data["obstacle"] = [{"type": "polygon", "points": [[-40.0, -40.0], [-30.0, -40.0], [-30.0, -30.0]]}]
    assert len(parse_scenario(data).obstacles) == 1
    data["obstacle"] = [{"type": "blob"}]
    with pytest.raises(ScenarioError, match=r"obstacle 1: key 'type' must be one of"):
        parse_scenario(data)


@pytest.mark.parametrize("command", ["solve", "chart", "check"])
def test_cli_refuses_invalid_input_with_exit_2_and_no_files(tmp_path, capsys, command):
    data = tmp_path / "bad.toml"
    data.write_text(bundled_scenario_path("transit_a").read_text().replace("elbow = 1", "elbow = 7"))
    out = tmp_path / "out"
    args = [command, str(data)] + ([] if command == "check" else ["--out", str(out)])
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "robot2: key 'elbow' must be -1 or +1, got 7" in err
    assert "Traceback" not in err
    assert not out.exists()


def test_an_unknown_bundled_name_lists_the_bundled_ones():
    with pytest.raises(ScenarioError, match=r"no bundled scenario named 'coridor'; there are .*corridor"):
        bundled_scenario_path("coridor")
