"""ROS 2 export: the motion as ``trajectory_msgs/msg/JointTrajectory`` messages, in YAML and in a rosbag2.

The layout is a contract that tools outside the project read (docs/SCENARIO.md): in the folder
given to ``--ros``, ``robot1.yaml``, ``robot2.yaml`` ... ``robotN.yaml`` (each arm's message in
its own field names), ``cell.yaml`` (one message with every joint of the cell, for one
``joint_trajectory_controller`` that keeps the arms in step) and the bag folder ``bag``, whose
topics ``/robot1/joint_trajectory`` ... ``/robotN/joint_trajectory`` and ``/cell/joint_trajectory``
hold one message each. Every point is a row of ``trajectory.csv``: the same positions, velocities
and accelerations, and its time rounded to the nanosecond by :func:`nanoseconds`. Every message
carries the same ``header.stamp``: 0 (start on receipt) or the start time asked for, so that
controllers of separate arms start together however late each receives its message.

The bag is written by the pure-Python ``rosbags`` library (the ``ros`` extra), imported only
here, so the base install never needs it. Its storage is MCAP, because rosbags writes an MCAP
file with a plain exclusive ``open``, whereas its sqlite3 writer opens the database through an
SQLite URI (``file:PATH``): a folder name holding ``#`` or ``?`` silently puts the database
outside the bag, which is then left without one (rosbags 0.11.9). MCAP is also rosbag2's default
storage since ROS 2 Iron. The metadata is version 8, the oldest rosbags writes: version 9 lists
QoS profiles in a form older rosbag2 readers (Humble's) fail to parse. The messages carry the
Jazzy type definitions.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Final, Literal

import numpy as np
from numpy.typing import NDArray

from ...chart.cell import Cell
from ...chart.scenario import Scenario
from ...chart.types import FloatArray
from ..model.trajectory import Trajectory
from .files import FolderWriter, Output, Writer, text_writer

#: The message type of every topic.
MESSAGE_TYPE = "trajectory_msgs/msg/JointTrajectory"
#: The bag folder's name inside the ROS output folder.
BAG_NAME = "bag"
#: rosbag2 metadata version written (see the module docstring).
BAG_VERSION: Final[Literal[8]] = 8
#: The one sentence that tells how to get the library the export needs.
MISSING_ROSBAGS = "--ros needs the rosbags library, which the ros extra installs: pip install 'coordchart[ros]'"
NANOSECONDS = 10**9


#: The name of the message that holds every joint of the cell (``cell.yaml``, ``/cell/joint_trajectory``).
CELL = "cell"


@dataclass(frozen=True)
class JointTrajectory:
    """One exported motion, as the fields of a ``trajectory_msgs/JointTrajectory``.

    Parameters
    ----------
    name : str
        ``"robotK"`` or :data:`CELL`: the topic is ``/NAME/joint_trajectory``.
    joint_names : tuple of str
        The joint names, one per column.
    time_from_start : ndarray of int64, shape (n,)
        Each point's time, ns.
    positions, velocities, accelerations : ndarray, shape (n, joints)
        rad, rad/s, rad/s^2.
    stamp : tuple of int
        ``header.stamp`` as ``(sec, nanosec)``: 0 starts on receipt, else the time at which the motion starts.
    """

    name: str
    joint_names: tuple[str, ...]
    time_from_start: NDArray[np.int64]
    positions: FloatArray
    velocities: FloatArray
    accelerations: FloatArray
    stamp: tuple[int, int] = (0, 0)

    @property
    def topic(self) -> str:
        """The bag topic of this message."""
        return f"/{self.name}/joint_trajectory"

    def stamp_sec_nanosec(self) -> tuple[int, int]:
        """``header.stamp`` as ``sec`` and ``nanosec``."""
        return self.stamp

    def sec_nanosec(self) -> tuple[list[int], list[int]]:
        """``time_from_start`` as the message's ``sec`` and ``nanosec`` (``0 <= nanosec < 1e9``), each of length n."""
        seconds, nanos = np.divmod(self.time_from_start, NANOSECONDS)
        return seconds.tolist(), nanos.tolist()


def nanoseconds(t: FloatArray) -> NDArray[np.int64]:
    """Times in s to whole nanoseconds: ``t * 1e9`` in double precision, rounded half to even.

    The product's rounding error (below 2e-4 ns for any motion of less than a day) matters
    only within that distance of a half nanosecond; the function is deterministic, and the
    YAML files and the bag take their times from it alike.
    """
    return np.rint(np.asarray(t, dtype=float) * NANOSECONDS).astype(np.int64)


def joint_trajectories(
    scenario: Scenario | Cell, trajectory: Trajectory, start: float = 0.0
) -> tuple[JointTrajectory, ...]:
    """Each arm's message, then the cell's with every joint, from the exported samples.

    ``-0.0`` is written as ``0.0``, as in the CSV; ``start`` (s, e.g. a UNIX time; 0: on receipt)
    is every message's ``header.stamp``.
    """
    times, stamp = nanoseconds(trajectory.t), _sec_nanosec(start)

    def message(name: str, joints: slice, joint_names: tuple[str, ...]) -> JointTrajectory:
        return JointTrajectory(
            name=name,
            joint_names=joint_names,
            time_from_start=times,
            positions=trajectory.q[:, joints] + 0.0,
            velocities=trajectory.qd[:, joints] + 0.0,
            accelerations=trajectory.qdd[:, joints] + 0.0,
            stamp=stamp,
        )

    arms = [
        message(f"robot{k + 1}", slice(2 * k, 2 * k + 2), robot.arm.joint_names)
        for k, robot in enumerate(scenario.robots)
    ]
    every_joint = tuple(name for robot in scenario.robots for name in robot.arm.joint_names)
    return (*arms, message(CELL, slice(0, len(every_joint)), every_joint))


def _sec_nanosec(seconds: float) -> tuple[int, int]:
    """A time in s as whole seconds and nanoseconds, the fraction rounded on its own (a UNIX time in ns
    is beyond a double's 53 bits)."""
    whole = int(seconds // 1)
    nanos = round((seconds - whole) * NANOSECONDS)
    return (whole + 1, 0) if nanos == NANOSECONDS else (whole, nanos)


def require_rosbags() -> None:
    """Import rosbags, or raise :class:`ImportError` with :data:`MISSING_ROSBAGS`."""
    try:
        import rosbags.rosbag2
        import rosbags.typesys  # noqa: F401
    except ImportError:
        raise ImportError(MISSING_ROSBAGS) from None


def ros_outputs(
    scenario: Scenario | Cell, trajectory: Trajectory, folder: str | Path, start: float = 0.0
) -> list[Output]:
    """``robot1.yaml`` ... ``robotN.yaml``, ``cell.yaml`` and the bag folder in ``folder``, for
    :func:`~.files.commit_all`; ``start`` is every message's ``header.stamp``, s (0: on receipt).

    Raises
    ------
    ImportError
        If rosbags is not installed (before anything is written).
    """
    require_rosbags()
    folder = Path(folder)
    messages = joint_trajectories(scenario, trajectory, start)
    files: list[Output] = [(folder / f"{m.name}.yaml", yaml_writer(m)) for m in messages]
    files.append((folder / BAG_NAME, FolderWriter(lambda path: write_bag(path, messages))))
    return files


def ros_targets(folder: str | Path, arms: int = 2) -> list[tuple[Path, bool]]:
    """What :func:`ros_outputs` writes in ``folder`` for ``arms`` arms, known before there is a trajectory: each
    path and whether it is a folder (for :func:`~.files.check_targets`)."""
    folder = Path(folder)
    names = [f"robot{k + 1}" for k in range(arms)] + [CELL]
    return [(folder / f"{name}.yaml", False) for name in names] + [(folder / BAG_NAME, True)]


def yaml_writer(message: JointTrajectory) -> Writer:
    """A writer of the message as YAML in the message's field names; floats lossless (shortest ``repr``).

    Written by hand rather than by a YAML library: an export may hold two million points.
    """

    def write(handle: IO[str]) -> None:
        names = "".join(f"- {json.dumps(name, ensure_ascii=False)}\n" for name in message.joint_names)
        sec, nanosec = message.stamp_sec_nanosec()
        handle.write(
            f"header:\n  stamp: {{sec: {sec}, nanosec: {nanosec}}}\n  frame_id: ''\njoint_names:\n{names}points:\n"
        )
        values = ", ".join(["%s"] * len(message.joint_names))
        point = (
            f"- positions: [{values}]\n  velocities: [{values}]\n  accelerations: [{values}]\n  effort: []\n"
            "  time_from_start: {sec: %d, nanosec: %d}\n"
        )
        rows = _yaml_rows(np.column_stack([message.positions, message.velocities, message.accelerations]))
        for row, sec, nanosec in zip(rows, *message.sec_nanosec(), strict=True):
            handle.write(point % (*row, sec, nanosec))

    return text_writer(write)


def _yaml_rows(table: FloatArray) -> list[list[float | str]]:
    """The table's rows as Python floats, except those whose ``repr`` has no decimal point, as fixed text.

    ``repr`` writes ``1e-05`` and ``2e+16``, which YAML 1.1 readers (PyYAML, used by ROS 2's own tools)
    take for strings; only magnitudes below 1e-4 or from 1e16 on can be written so.
    """
    rows: list[list[float | str]] = table.tolist()
    magnitude = np.abs(table)
    for i, j in np.argwhere(((magnitude < 1e-4) & (magnitude > 0.0)) | (magnitude >= 1e16)).tolist():
        text = repr(rows[i][j])
        if "." not in text:
            rows[i][j] = text.replace("e", ".0e")
    return rows


def write_bag(path: Path, messages: tuple[JointTrajectory, ...]) -> None:
    """Create the rosbag2 folder ``path`` (MCAP storage): one message per topic, received at t = 0."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP) as bag:
        for message in messages:
            connection = bag.add_connection(message.topic, MESSAGE_TYPE, typestore=store)
            # A receive time of 0 keeps the bag the same from run to run; header.stamp says when to start.
            bag.write(connection, 0, store.serialize_cdr(_message(store, message), MESSAGE_TYPE))


def _message(store: Any, message: JointTrajectory) -> Any:
    """The rosbags message object; a zero header stamp tells a controller to start on receipt."""
    types = store.types
    sec, nanosec = message.stamp_sec_nanosec()
    stamp = types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
    point, duration = types["trajectory_msgs/msg/JointTrajectoryPoint"], types["builtin_interfaces/msg/Duration"]
    no_effort = np.empty(0)  # one array for every point: a bag of two million points is held in memory
    points = [
        point(
            positions=message.positions[k],
            velocities=message.velocities[k],
            accelerations=message.accelerations[k],
            effort=no_effort,
            time_from_start=duration(sec=sec, nanosec=nanosec),
        )
        for k, (sec, nanosec) in enumerate(zip(*message.sec_nanosec(), strict=True))
    ]
    header = types["std_msgs/msg/Header"](stamp=stamp, frame_id="")
    return types[MESSAGE_TYPE](header=header, joint_names=list(message.joint_names), points=points)
