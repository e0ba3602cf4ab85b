"""Hostile scenario input: one sentence naming robot, key and value, never a traceback, a hang or a blow-up."""

from __future__ import annotations

import os
import re
import resource
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from coordchart.chart import (
    ScenarioError,
    ScenarioWarning,
    build_chart,
    line_path,
    load_scenario,
    parse_scenario,
    polyline_path,
)
from coordchart.chart.scenario import MAX_FILE_BYTES, MAX_SHARP_CORNERS, bundled_scenario_path
from coordchart.schedule.cli.main import main
from support.cells import INDEPENDENT_CHECK, ROOT, scenario_data, solved, toml_text

#: Only a guard against a hang or a runaway read: each case takes well under a second.
GUARD_SECONDS = 120
#: Address space given to a guarded subprocess, bytes: enough for numpy, far from the machine's memory.
GUARD_MEMORY = 4 * 2**30
LINE = ([41.14, 20.66], [-24.36, 26.69])  # robot 1's designated line in transit_a
HUGE = int("1" * 400)


def with_value(dotted: str, value) -> dict:
    """transit_a with ``section.key`` (``robot2.path.start`` reaches into the path table) set to ``value``."""
    data = scenario_data("transit_a")
    *tables, key = dotted.split(".")
    target = data
    for name in tables:
        target = target.setdefault(name, {})
    target[key] = value
    return data


NUMERIC_KEYS = {
    "schedule.clearance": (HUGE, r"\[schedule\]: key 'clearance' must not exceed 1e\+06 in magnitude"),
    "robot1.base": ([HUGE, 0.0], r"robot1: key 'base' must not exceed 1e\+06 in magnitude"),
    "robot1.links": ([37.0, HUGE], r"robot1: key 'links' must not exceed 1e\+06 in magnitude"),
    "robot1.heading": (HUGE, r"robot1: key 'heading' must not exceed 1000 in magnitude"),
    "robot2.radius": (HUGE, r"robot2: key 'radius' must not exceed 1e\+06 in magnitude"),
    "robot2.elbow": (HUGE, r"robot2: key 'elbow' must be -1 or \+1"),
    "robot1.velocity_limit": ([HUGE, 3.0], r"robot1: key 'velocity_limit' must not exceed 1.79769e\+308"),
    "robot2.acceleration_limit": ([8.0, -HUGE], r"robot2: key 'acceleration_limit' must not exceed 1.79769e\+308"),
    "robot1.joint_limits": ([[-HUGE, 3.0], [-3.0, 0.0]], r"robot1: key 'joint_limits' must not exceed 1.79769e\+308"),
    "robot2.path.start": ([HUGE, 21.29], r"robot2: key 'path.start' must not exceed 1e\+06 in magnitude"),
}


@pytest.mark.parametrize("dotted", NUMERIC_KEYS)
def test_a_400_digit_integer_is_refused_at_any_numeric_key(dotted):
    value, message = NUMERIC_KEYS[dotted]
    with pytest.raises(ScenarioError, match=message + r".*an integer of 400 digits"):
        parse_scenario(with_value(dotted, value))


@pytest.mark.parametrize(
    ("path", "message"),
    [
        ({"type": "arc", "start": LINE[0], "via": [HUGE, 1.0], "end": LINE[1]}, r"robot1: key 'path.via' must not"),
        ({"type": "polyline", "points": [LINE[0], [HUGE, 1.0]]}, r"robot1: key 'path.points' must not exceed 1e\+06"),
        ({"type": "polyline", "points": list(LINE), "blend": HUGE}, r"robot1: key 'path.blend' must not exceed"),
    ],
)
def test_a_400_digit_integer_is_refused_in_every_path_type(path, message):
    with pytest.raises(ScenarioError, match=message + r".*an integer of 400 digits"):
        parse_scenario(with_value("robot1.path", path))


@pytest.mark.parametrize(
    "entry",
    [
        {"type": "point", "at": [HUGE, 0.0]},
        {"type": "segment", "start": [0.0, 0.0], "end": [0.0, HUGE]},
        {"type": "disc", "centre": [0.0, 0.0], "radius": HUGE},
        {"type": "polygon", "points": [[0.0, 0.0], [1.0, 0.0], [0.0, HUGE]]},
    ],
)
def test_a_400_digit_integer_is_refused_in_every_obstacle(entry):
    with pytest.raises(ScenarioError, match=r"obstacle 1: key '\w+' must not exceed 1e\+06 .*an integer of 400 digits"):
        parse_scenario(with_value("obstacle", [entry]))


def scenario_file(folder: Path, replace: str, by: str) -> Path:
    """transit_a's file with one piece of text replaced."""
    text = (ROOT / "chart" / "scenarios" / "transit_a.toml").read_text()
    assert replace in text
    path = folder / "hostile.toml"
    path.write_text(text.replace(replace, by, 1))
    return path


def test_the_command_refuses_a_400_digit_integer_with_exit_2_and_one_sentence(tmp_path, capsys):
    path = scenario_file(tmp_path, "heading = 0.0", f"heading = {HUGE}")
    assert main(["check", str(path)]) == 2
    error = capsys.readouterr().err.strip()
    assert "\n" not in error and "robot1: key 'heading'" in error and "an integer of 400 digits" in error


def test_an_integer_too_long_for_python_is_invalid_toml(tmp_path):
    path = scenario_file(tmp_path, "heading = 0.0", "heading = " + "1" * 5000)
    with pytest.raises(ScenarioError, match=r"is not valid TOML: Exceeds the limit \(4300 digits\)"):
        load_scenario(path)


def test_deeply_nested_arrays_are_invalid_toml(tmp_path):
    path = tmp_path / "nested.toml"
    path.write_text("x = " + "[" * 1000 + "]" * 1000 + "\n")
    with pytest.raises(ScenarioError, match=r"nested.toml' is not valid TOML: its arrays or tables nest too deep"):
        load_scenario(path)


@pytest.mark.parametrize("kind", [[], {}, 3])
def test_a_path_or_obstacle_type_that_is_no_string_is_refused(kind):
    with pytest.raises(ScenarioError, match=r"robot2: key 'path.type' must be one of \['arc', 'line', 'polyline'\]"):
        parse_scenario(with_value("robot2.path", {"type": kind}))
    with pytest.raises(ScenarioError, match=r"obstacle 1: key 'type' must be one of \['disc', "):
        parse_scenario(with_value("obstacle", [{"type": kind}]))


def test_path_type_list_in_a_file(tmp_path):
    path = scenario_file(tmp_path, 'path = { type = "line"', "path = { type = []")
    with pytest.raises(ScenarioError, match=r"robot1: key 'path.type' must be one of .*, got \[\]"):
        load_scenario(path)


def test_a_file_larger_than_the_cap_is_refused_unread(tmp_path):
    path = scenario_file(tmp_path, "[schedule]", "#" * MAX_FILE_BYTES + "\n[schedule]")
    with pytest.raises(ScenarioError, match=r"hostile.toml' is larger than 1048576 bytes \(1 MiB\)"):
        load_scenario(path)


def _limited_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (GUARD_MEMORY, GUARD_MEMORY))


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
def test_an_endless_device_is_refused_after_the_cap(device):
    """Read in a subprocess with limited memory and a timeout: a regression must not take the machine along."""
    if not os.path.exists(device):
        pytest.skip(f"{device} is not available")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    command = [sys.executable, "-m", "coordchart"]
    done = subprocess.run(
        [*command, "check", device],
        env=env,
        capture_output=True,
        text=True,
        timeout=GUARD_SECONDS,
        preexec_fn=_limited_memory,
    )
    assert done.returncode == 2, done.stderr
    assert re.fullmatch(rf"coordchart: invalid scenario: scenario file '{device}' is not a regular file\n", done.stderr)


ABSURD = {
    "heading 1e17": ("robot1.heading", 1e17, r"robot1: key 'heading' must not exceed 1000 in magnitude, got 1e\+17"),
    "heading 1e308": ("robot2.heading", -1e308, r"robot2: key 'heading' must not exceed 1000 .*, got -1e\+308"),
    "links 1e154": ("robot1.links", [1e154, 1e154], r"robot1: key 'links' must not exceed .*\[1e\+154, 1e\+154\]"),
    "base": ("robot2.base", [2e6, 0.0], r"robot2: key 'base' must not exceed 1e\+06 .*, got \[2000000.0, 0.0\]"),
    "radius": ("robot1.radius", 1e7, r"robot1: key 'radius' must not exceed 1e\+06 in magnitude, got 10000000.0"),
    "clearance": ("schedule.clearance", 1e300, r"\[schedule\]: key 'clearance' must not exceed 1e\+06"),
    "path end": ("robot1.path.end", [-1e9, 26.69], r"robot1: key 'path.end' must not exceed 1e\+06"),
}


@pytest.mark.parametrize("case", ABSURD)
def test_absurd_magnitudes_are_refused(case):
    dotted, value, message = ABSURD[case]
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(with_value(dotted, value))


def test_a_heading_beyond_a_full_turn_warns_once_that_headings_are_radians():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scenario = parse_scenario(with_value("robot1.heading", 90))
    assert [str(w.message) for w in caught if issubclass(w.category, ScenarioWarning)] == [
        "robot1: key 'heading' is 90 rad, more than a full turn: headings are in radians, not degrees"
    ]
    assert scenario.arms[0].heading == 90.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parse_scenario(with_value("robot1.heading", -6.0))


def test_the_command_line_shows_the_heading_warning_as_one_line(tmp_path, capsys):
    text = re.sub(
        r"^heading = .*$",
        "heading = 90.0",
        (ROOT / "chart/scenarios/transit_a.toml").read_text(),
        count=1,
        flags=re.MULTILINE,
    )
    path = tmp_path / "degrees.toml"
    path.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        shown = warnings.showwarning
        assert main(["check", str(path)]) == 0
        assert warnings.showwarning is shown  # the CLI leaves the caller's warning display as it was
    err = capsys.readouterr().err
    assert err == (
        "coordchart: warning: robot1: key 'heading' is 90 rad, more than a full turn: headings are in radians, "
        "not degrees\n"
    )


def test_small_limits_are_not_refused():
    scenario = parse_scenario(with_value("robot1.velocity_limit", [1e-3, 1e-3]))
    assert scenario.arms[0].velocity_limit == (1e-3, 1e-3)


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("velocity_limit", [1e6, 1e6]),
        ("velocity_limit", [2.0, 1e300]),
        ("velocity_limit", [5e-324, 1.0]),
        ("acceleration_limit", [1e308, 10.0]),
        ("acceleration_limit", [10.0, 9223372036854775807]),
        ("jerk_limit", [1e-300, 1.0]),
    ],
)
def test_limits_outside_their_documented_range_are_refused_at_once(key, value):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy warning on the way either
        with pytest.raises(ScenarioError, match=rf"robot1: key '{key}' must lie between"):
            parse_scenario(with_value(f"robot1.{key}", value))


@pytest.mark.parametrize("length", [1e-3, 1e-6, 1e-12])
def test_the_joint_path_of_a_very_short_line_scales_with_its_length(length):
    """The chart side of short paths: at the shared end, dq/ds and d2q/ds2 scale exactly like L and L^2.

    (TOPPRA's failure on lines near 1e-3 long comes from its fixed tolerances on the unscaled parameter.)
    """
    end = np.asarray(LINE[1])
    start = end - length * (end - LINE[0]) / np.hypot(*(end - LINE[0]))
    short = parse_scenario(with_value("robot1.path", {"type": "line", "start": start.tolist(), "end": list(end)}))
    path = short.robots[0].path
    unit = end - (end - start) / path.length  # the same direction (as rounded), length 1
    reference = parse_scenario(with_value("robot1.path", {"type": "line", "start": unit.tolist(), "end": list(end)}))
    _, dq, ddq = short.robots[0].evaluate([1.0])
    _, dq1, ddq1 = reference.robots[0].evaluate([1.0])
    assert np.allclose(dq, path.length * dq1, rtol=1e-6, atol=0.0)
    assert np.allclose(ddq, path.length**2 * ddq1, rtol=1e-6, atol=0.0)
    assert build_chart(short, columns=21).columns == 21


def scaled(name: str, factor: float) -> dict:
    """A bundled scenario with every length (bases, links, radii, clearance, path points, blends) times ``factor``."""
    data = scenario_data(name)
    data["schedule"]["clearance"] *= factor
    for robot in ("robot1", "robot2"):
        table = data[robot]
        table["base"] = [factor * v for v in table["base"]]
        table["links"] = [factor * v for v in table["links"]]
        table["radius"] *= factor
        path = table["path"]
        for key in ("start", "via", "end"):
            if key in path:
                path[key] = [factor * v for v in path[key]]
        if "points" in path:
            path["points"] = [[factor * v for v in p] for p in path["points"]]
        if "blend" in path:
            path["blend"] *= factor
    return data


@pytest.mark.slow
def test_the_corridor_scaled_by_1e_3_plans_the_same_motion():
    """Joint angles do not change with the scale, so neither may the plan: the planning standoff shrinks with the
    cell (it used to be 1e-3 length units whatever the size, wider than these links' radii)."""
    from coordchart.schedule import solve

    small = solve(parse_scenario(scaled("corridor", 1e-3), name="corridor_small"))
    assert small.verification.passed
    assert small.duration == pytest.approx(solved("corridor").duration, abs=2e-3)


@pytest.mark.parametrize("length", [1e-6, 1e-12])
def test_both_arms_on_very_short_lines_solve_and_pass_the_independent_check(tmp_path, length):
    """A motion of one 1 ms step (two rows): no second difference to reduce, and a tip rounding of 1e-14 is no
    path error even on a path of 1e-12."""
    data = scenario_data("transit_a")
    for robot, step in (("robot1", length), ("robot2", -length)):
        start = data[robot]["path"]["start"]
        data[robot]["path"] = {"type": "line", "start": start, "end": [start[0] + step, start[1]]}
    path = tmp_path / "short.toml"
    path.write_text(toml_text(data))
    assert main(["solve", str(path), "--out", str(tmp_path / "out"), "--no-figures"]) == 0
    audit = [sys.executable, str(INDEPENDENT_CHECK), str(path), str(tmp_path / "out")]
    checked = subprocess.run(audit, capture_output=True, text=True, timeout=GUARD_SECONDS)
    assert checked.returncode == 0, checked.stdout + checked.stderr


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


def arc_polyline(points: int) -> np.ndarray:
    """``points`` points on robot 1's radius-40 arc over 100 degrees (a CAD export of a curve)."""
    angle = np.radians(np.linspace(30.0, 130.0, points))
    return 40.0 * np.column_stack([np.cos(angle), np.sin(angle)])


@pytest.mark.slow
def test_a_blended_polyline_of_10000_points_solves_and_passes_the_independent_check(tmp_path):
    """Every corner becomes an arc, 19,996 pieces in all: the time laws' grids share one lattice around the
    piece joints, so they grow with the path's length, not with its number of pieces."""
    data = scenario_data("transit_a")
    data["robot1"]["path"] = {"type": "polyline", "points": arc_polyline(10_000).tolist(), "blend": 20.0}
    path = tmp_path / "cad.toml"
    path.write_text(toml_text(data))
    assert len(load_scenario(path).robots[0].path.pieces) == 2 * 10_000 - 3
    assert main(["solve", str(path), "--out", str(tmp_path / "out"), "--no-figures", "--quiet"]) == 0
    audit = [sys.executable, str(INDEPENDENT_CHECK), str(path), str(tmp_path / "out")]
    checked = subprocess.run(audit, capture_output=True, text=True, timeout=GUARD_SECONDS)
    assert checked.returncode == 0, checked.stdout + checked.stderr


def test_a_path_with_more_sharp_corners_than_the_cap_is_refused(tmp_path, capsys):
    data = scenario_data("transit_a")
    data["robot1"]["path"] = {"type": "polyline", "points": arc_polyline(MAX_SHARP_CORNERS + 2).tolist()}
    assert len(parse_scenario(data).robots[0].corners) == MAX_SHARP_CORNERS
    data["robot1"]["path"]["points"] = arc_polyline(MAX_SHARP_CORNERS + 3).tolist()
    path = tmp_path / "sharp.toml"
    path.write_text(toml_text(data))
    assert main(["check", str(path)]) == 2
    message = capsys.readouterr().err
    assert f"robot1: key 'path.points' has {MAX_SHARP_CORNERS + 1} sharp corners" in message
    assert "'path.blend'" in message and message.count("\n") == 1


@pytest.mark.parametrize(
    "targets",
    [
        ["--out", "{tmp}/O", "--ros", "{tmp}/O/trajectory.csv"],
        ["--out", "{tmp}/afile"],
        ["--out", "{tmp}/O", "--ros", "{tmp}/afile"],
    ],
    ids=["ros-inside-a-file-output", "out-is-a-file", "ros-is-a-file"],
)
def test_output_places_that_cannot_hold_the_outputs_are_refused_before_planning(tmp_path, capsys, monkeypatch, targets):
    """Exit 2 with one sentence naming the path, before any planning, and nothing created."""
    import coordchart.schedule.pipeline.solve as pipeline

    def never(*args, **kwargs):
        raise AssertionError("solve() ran although the outputs cannot be written")

    monkeypatch.setattr(pipeline, "solve", never)
    (tmp_path / "afile").write_text("")
    argv = ["solve", str(bundled_scenario_path("transit_b")), "--no-figures"]
    argv += [word.format(tmp=tmp_path) for word in targets]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot write the outputs" in err and str(tmp_path) in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["solve", "--out", ""], "--out must name a folder"),
        (["solve", "--dt", "-inf", "--out", "x"], "--dt must be between"),
        (["solve"], "the following arguments are required: --out"),
    ],
    ids=["empty-out", "negative-infinite-dt", "missing-out"],
)
def test_usage_errors_are_one_sentence(argv, says, capsys):
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse's own errors leave through SystemExit
        code = exit_.code
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and says in err


def test_a_fifo_with_no_writer_is_refused_at_once(tmp_path, capsys):
    fifo = tmp_path / "cell.toml"
    os.mkfifo(fifo)
    assert main(["check", str(fifo)]) == 2
    assert "is not a regular file" in capsys.readouterr().err


def test_a_byte_order_mark_is_read_as_utf8(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + bundled_scenario_path("transit_b").read_bytes())
    assert main(["check", str(path)]) == 0


def test_a_deep_dotted_key_is_refused_before_parsing(tmp_path, capsys):
    """tomllib is superlinear in a dotted key's parts: 20,000 parts took over 60 s and 2 GB."""
    path = tmp_path / "deep.toml"
    path.write_text(".".join(["a"] * 20_000) + " = 1\n")
    assert main(["check", str(path)]) == 2
    assert "has a dotted key of 20000 parts" in capsys.readouterr().err


@pytest.mark.parametrize("written", [-1.0, 1.0])
def test_elbow_written_as_a_float_is_the_same_branch(written):
    as_float = parse_scenario(with_value("robot1.elbow", written)).arms[0].elbow
    assert as_float == int(written) and isinstance(as_float, int)
