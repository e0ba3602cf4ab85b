"""Writing outputs atomically: every file goes to a temporary name first, then is renamed into place.

A failed run leaves no partial file, and an earlier run's file survives until
the new one is complete.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import IO, Any

import numpy as np

from schedule.motion import Trajectory

CSV_COLUMNS = (
    "t,s1,s2,robot1_q1,robot1_q2,robot2_q1,robot2_q2,robot1_qd1,robot1_qd2,robot2_qd1,robot2_qd2,"
    "robot1_qdd1,robot1_qdd2,robot2_qdd1,robot2_qdd2"
)


def commit_all(files: Iterable[tuple[Path, Callable[[IO[str]], None]]]) -> list[Path]:
    """Write several files to temporaries, and rename them into place only once all succeeded."""
    staged: list[tuple[str, Path]] = []
    try:
        for path, write in files:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
            staged.append((temporary, path))
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as handle:
                write(handle)
            os.chmod(temporary, 0o666 & ~_umask())
        for temporary, path in staged:
            os.replace(temporary, path)
    finally:
        for temporary, _ in staged:
            if os.path.exists(temporary):
                os.unlink(temporary)
    return [path for _, path in staged]


def _umask() -> int:
    """The process umask (mkstemp creates files private; outputs get the usual permissions)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def trajectory_writer(trajectory: Trajectory) -> Callable[[IO[str]], None]:
    """A writer of ``trajectory.csv``: the contract's columns, 17 significant digits (lossless doubles)."""
    # Adding 0.0 turns -0.0 into 0.0, so a controller reading "at rest" sees plain zeros.
    table = np.column_stack([trajectory.t, trajectory.s, trajectory.q, trajectory.qd, trajectory.qdd]) + 0.0

    def write(handle: IO[str]) -> None:
        handle.write(CSV_COLUMNS + "\n")
        np.savetxt(handle, table, delimiter=",", fmt="%.17g")

    return write


def json_writer(document: Any) -> Callable[[IO[str]], None]:
    """A writer of a JSON document (NaN written as null)."""

    def write(handle: IO[str]) -> None:
        json.dump(_finite(document), handle, indent=2)
        handle.write("\n")

    return write


def _finite(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def read_trajectory(path: str | Path) -> Trajectory:
    """Read a ``trajectory.csv`` back into a :class:`Trajectory` (the first 15 columns)."""
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return Trajectory(table[:, 0], table[:, 1:3], table[:, 3:7], table[:, 7:11], table[:, 11:15])
