"""``coordchart solve --ros DIR``: the JointTrajectory YAML files and the rosbag2, read back by rosbags and PyYAML."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import coordchart.schedule.pipeline.solve  # noqa: F401 - the module whose solve() is patched
import numpy as np
import pytest
import yaml
from coordchart.chart import bundled_scenario_path
from coordchart.errors import OutputError
from coordchart.schedule.cli.main import main
from coordchart.schedule.io import ros
from coordchart.schedule.io.files import FolderWriter, commit_all, read_trajectory, text_writer
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from support.cells import scenario_data, solved, toml_text

#: Robot 1 named in the file, robot 2 left to the default.
NAMES = {"robot1": ("shoulder", 'elbow "inner"'), "robot2": ("robot2_joint1", "robot2_joint2")}
#: Each message: its name, its topic, its joint names and the CSV columns it holds; the cell's has all four
#: joints (one controller keeps the arms in step).
MESSAGES = (
    ("robot1", "/robot1/joint_trajectory", NAMES["robot1"], slice(0, 2)),
    ("robot2", "/robot2/joint_trajectory", NAMES["robot2"], slice(2, 4)),
    ("cell", "/cell/joint_trajectory", (*NAMES["robot1"], *NAMES["robot2"]), slice(0, 4)),
)
TOPICS = tuple(topic for _, topic, _, _ in MESSAGES)


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    """One CLI solve of transit_b with robot 1's joints named, ``--ros ROOT/ros``; returns ``ROOT``."""
    root = tmp_path_factory.mktemp("ros")
    data = scenario_data("transit_b")
    data["robot1"]["joint_names"] = list(NAMES["robot1"])
    scenario = root / "named.toml"
    scenario.write_text(toml_text(data))
    assert main(["solve", str(scenario), "--out", str(root), "--ros", str(root / "ros"), "--no-figures"]) == 0
    return root


def _bag_messages(bag: Path) -> dict[str, list]:
    """Topic -> its deserialized messages, each with its message type checked."""
    messages: dict[str, list] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        assert sorted(c.topic for c in reader.connections) == sorted(TOPICS)
        assert {c.msgtype for c in reader.connections} == {ros.MESSAGE_TYPE}
        for connection, _, raw in reader.messages():
            messages.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    return messages


def _seconds(sec: int, nanosec: int) -> float:
    assert 0 <= nanosec < 10**9
    return sec + nanosec * 1e-9


def _check_points(csv, joints: slice, times, positions, velocities, accelerations) -> None:
    """The points of the CSV's ``joints`` columns: times to 1 ns, the rest to 1e-9."""
    assert np.max(np.abs(np.asarray(times) - csv.t)) <= 1e-9
    for values, column in ((positions, csv.q), (velocities, csv.qd), (accelerations, csv.qdd)):
        np.testing.assert_allclose(values, column[:, joints], rtol=0.0, atol=1e-9)


@pytest.mark.slow
def test_the_bag_holds_one_message_per_arm_with_the_csv_rows(run):
    csv = read_trajectory(run / "trajectory.csv")
    messages = _bag_messages(run / "ros" / "bag")
    assert {topic: len(found) for topic, found in messages.items()} == dict.fromkeys(TOPICS, 1)
    for _, topic, names, joints in MESSAGES:
        (message,) = messages[topic]
        assert tuple(message.joint_names) == names
        assert (message.header.stamp.sec, message.header.stamp.nanosec) == (0, 0)
        points = message.points
        assert len(points) == len(csv.t) and all(len(p.effort) == 0 for p in points)
        _check_points(
            csv,
            joints,
            [_seconds(p.time_from_start.sec, p.time_from_start.nanosec) for p in points],
            [p.positions for p in points],
            [p.velocities for p in points],
            [p.accelerations for p in points],
        )


@pytest.mark.slow
def test_the_yaml_files_are_the_messages_in_their_own_field_names(run):
    csv = read_trajectory(run / "trajectory.csv")
    for name, _, names, joints in MESSAGES:
        document = yaml.safe_load((run / "ros" / f"{name}.yaml").read_text())
        assert set(document) == {"header", "joint_names", "points"}
        assert document["header"] == {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}
        assert tuple(document["joint_names"]) == names
        points = document["points"]
        assert all(set(p) == {"positions", "velocities", "accelerations", "effort", "time_from_start"} for p in points)
        numbers = [v for p in points for key in ("positions", "velocities", "accelerations") for v in p[key]]
        assert all(type(v) is float for v in numbers)  # no string or int where ROS expects float64
        _check_points(
            csv,
            joints,
            [_seconds(**p["time_from_start"]) for p in points],
            *([p[key] for p in points] for key in ("positions", "velocities", "accelerations")),
        )


@pytest.mark.slow
def test_yaml_and_bag_carry_the_same_nanoseconds(run):
    bag = _bag_messages(run / "ros" / "bag")[TOPICS[1]][0]
    document = yaml.safe_load((run / "ros" / "robot2.yaml").read_text())
    from_bag = [(p.time_from_start.sec, p.time_from_start.nanosec) for p in bag.points]
    assert from_bag == [(p["time_from_start"]["sec"], p["time_from_start"]["nanosec"]) for p in document["points"]]
    assert from_bag[:2] == [(0, 0), (0, 1_000_000)]


def test_nanoseconds_round_to_the_nearest_and_floats_stay_floats_in_yaml():
    assert ros.nanoseconds(np.array([0.0, 0.1, 1.0000000004, 1.0000000006, 2.5e-9])).tolist() == [
        0,
        100_000_000,
        1_000_000_000,
        1_000_000_001,
        2,  # a tie goes to even
    ]
    rows = ros._yaml_rows(np.array([[1e-05, -3e-07, 2e16, 1.5e-05, 0.0, 1.0]]))
    assert yaml.safe_load("[" + ", ".join(map(str, rows[0])) + "]") == [1e-05, -3e-07, 2e16, 1.5e-05, 0.0, 1.0]


def test_a_failing_bag_leaves_the_earlier_export_whole(tmp_path, monkeypatch):
    result = solved("transit_b")
    out, folder = tmp_path / "out", tmp_path / "out" / "ros"
    result.write(out, ros=folder)
    before = {p.relative_to(tmp_path): p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}

    def half_written(path: Path, messages) -> None:
        path.mkdir()
        (path / "bag.mcap").write_bytes(b"partial")
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(ros, "write_bag", half_written)
    with pytest.raises(OSError, match="No space left"):
        result.write(out, ros=folder)
    assert {p.relative_to(tmp_path): p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()} == before
    assert not [p for p in tmp_path.rglob(".*")]


def test_a_rerun_replaces_the_bag_whole(tmp_path):
    result = solved("transit_b")
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "from_an_earlier_run.db3").write_text("stale")
    result.write(tmp_path, ros=tmp_path)
    assert sorted(p.name for p in (tmp_path / "bag").iterdir()) == ["bag.mcap", "metadata.yaml"]
    assert sum(len(found) for found in _bag_messages(tmp_path / "bag").values()) == len(TOPICS)
    assert not [p for p in tmp_path.rglob(".*")]


def test_a_folder_name_with_uri_characters_keeps_the_bag_inside(tmp_path):
    """The reason for MCAP: rosbags' sqlite3 writer would put the database at ``tmp_path/run`` here."""
    folder = tmp_path / "run#1?x=%20"
    solved("transit_b").write(tmp_path / "out", ros=folder)
    assert sorted(p.name for p in (folder / "bag").iterdir()) == ["bag.mcap", "metadata.yaml"]
    assert {topic: len(found) for topic, found in _bag_messages(folder / "bag").items()} == dict.fromkeys(TOPICS, 1)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", folder.name]


def test_a_folder_commit_that_fails_later_restores_the_earlier_folder(tmp_path, monkeypatch):
    (tmp_path / "kept").mkdir()
    (tmp_path / "kept" / "old.txt").write_text("old")
    real = os.replace

    def failing_on_z(source, target):
        if Path(target).name == "z.txt":
            raise PermissionError(13, "Permission denied", str(target))  # a failure no check can foresee
        real(source, target)

    def folder(path: Path) -> None:
        path.mkdir()
        (path / "new.txt").write_text("new")

    monkeypatch.setattr(os, "replace", failing_on_z)
    with pytest.raises(PermissionError):
        commit_all([(tmp_path / "kept", FolderWriter(folder)), (tmp_path / "z.txt", text_writer(lambda h: None))])
    assert [p.name for p in (tmp_path / "kept").iterdir()] == ["old.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept"]


def test_a_file_that_would_replace_a_folder_is_refused_before_anything_is_staged(tmp_path):
    (tmp_path / "z.txt").mkdir()
    with pytest.raises(OutputError, match=r"z\.txt is a folder, where a file is to be written"):
        commit_all(
            [(tmp_path / "a.txt", text_writer(lambda h: None)), (tmp_path / "z.txt", text_writer(lambda h: None))]
        )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["z.txt"]


@pytest.mark.slow
def test_a_file_where_the_bag_goes_is_exit_2_and_nothing_is_written(tmp_path, capsys):
    (tmp_path / "ros").mkdir()
    (tmp_path / "ros" / "bag").write_text("not a bag")
    scenario = str(bundled_scenario_path("transit_b"))
    assert main(["solve", scenario, "--out", str(tmp_path), "--ros", str(tmp_path / "ros"), "--no-figures"]) == 2
    assert "bag is a file, where a folder is to be written" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["bag", "ros"]


def test_without_rosbags_ros_is_one_sentence_and_exit_2_before_solving(tmp_path, capsys, monkeypatch):
    def never(*args, **kwargs):
        raise AssertionError("solved although --ros cannot be written")

    monkeypatch.setattr(sys.modules["coordchart.schedule.pipeline.solve"], "solve", never)
    for module in [m for m in sys.modules if m == "rosbags" or m.startswith("rosbags.")]:
        monkeypatch.delitem(sys.modules, module)
    monkeypatch.setitem(sys.modules, "rosbags", None)  # import rosbags raises ImportError
    scenario = str(bundled_scenario_path("transit_b"))
    assert main(["solve", scenario, "--out", str(tmp_path), "--ros", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err == f"coordchart: {ros.MISSING_ROSBAGS}\n" and "pip install 'coordchart[ros]'" in err
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    "names",
    [["j1"], ["j1", "j1"], ["j1", ""], ["j1", "   "], ["j1", 2], "j1,j2", ["j1", "line\nbreak"]],
)
def test_an_invalid_joint_names_is_exit_2_with_one_sentence(tmp_path, capsys, names):
    data = scenario_data("transit_b")
    data["robot2"]["joint_names"] = names
    scenario = tmp_path / "bad.toml"
    scenario.write_text(toml_text(data))
    assert main(["solve", str(scenario), "--out", str(tmp_path / "out"), "--ros", str(tmp_path / "ros")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "robot2: key 'joint_names' must be two distinct non-empty names" in err
    assert not (tmp_path / "out").exists() and not (tmp_path / "ros").exists()


def test_a_start_time_stamps_every_message_alike():
    """--ros-start: one header.stamp for every message, so separately fed controllers start together."""
    result = solved("transit_b")
    messages = ros.joint_trajectories(result.scenario, result.trajectory, start=1_700_000_000.25)
    assert [m.name for m in messages] == ["robot1", "robot2", "cell"]
    assert {m.stamp_sec_nanosec() for m in messages} == {(1_700_000_000, 250_000_000)}
    assert all(np.array_equal(m.time_from_start, messages[0].time_from_start) for m in messages)


@pytest.mark.parametrize("value", ["-1", "nan", "1e300", "soon"])
def test_a_start_time_out_of_range_is_one_sentence(value, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["solve", "--out", "x", "--ros", "r", "--ros-start", value])
    assert exit_.value.code == 2 and "--ros-start must be seconds from 0 to 2147483647" in capsys.readouterr().err


def test_the_targets_checked_before_planning_are_the_files_the_export_writes(tmp_path):
    result = solved("transit_b")
    written = {
        (path, isinstance(write, ros.FolderWriter))
        for path, write in ros.ros_outputs(result.scenario, result.trajectory, tmp_path)
    }
    assert written == set(ros.ros_targets(tmp_path))
