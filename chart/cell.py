"""A cell of two or more arms, each on its designated path: every pair of them is a two-arm scenario.

A scenario file with tables ``[robot1]`` ... ``[robotN]`` (numbered from 1
without gaps) describes a cell of ``N`` arms sharing ``[schedule]`` and the
static obstacles. Each pair ``(i, j)``, ``i < j``, is the two-arm
:class:`~coordchart.chart.scenario.Scenario` of robot ``i`` (the s1 axis of its
chart) and robot ``j``: the seed's construction, unchanged, applies to it, and
a schedule of the cell keeps every pair's ``(s_i, s_j)`` out of that pair's
chart obstacles.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from itertools import combinations
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from .coordination import CoordinationChart, build_chart
from .paths import JointPath
from .scenario import Scenario, cell_settings, check_ends, read_toml, robot_of
from .virtual import Obstacle

#: The most arms a cell may hold.
MAX_ARMS = 16
#: A robot table's name, ``robot<number>``.
ROBOT_TABLE = re.compile(r"robot(0|[1-9][0-9]*)")


@dataclass(frozen=True)
class Cell:
    """A validated cell of ``N`` arms.

    Parameters
    ----------
    robots : tuple of JointPath
        Robot 1 to robot N, each an arm on its designated path.
    clearance : float
        Extra distance kept between the link surfaces of every pair, length unit.
    obstacles : tuple of Obstacle
        Static obstacles every designated path was checked against.
    name : str
        The file stem.
    source : Path or None
        The absolute path of the file it was loaded from.
    """

    robots: tuple[JointPath, ...]
    clearance: float = 0.0
    obstacles: tuple[Obstacle, ...] = ()
    name: str = "cell"
    source: Path | None = None

    @property
    def size(self) -> int:
        """``N``, the number of arms."""
        return len(self.robots)

    def pairs(self) -> list[tuple[int, int]]:
        """Every pair ``(i, j)`` of arm indices (from 0), ``i < j``, in order."""
        return list(combinations(range(self.size), 2))

    def pair(self, i: int, j: int) -> Scenario:
        """Robots ``i`` and ``j`` (indices from 0) as a two-arm scenario, robot ``i`` first."""
        label = f"{self.name} ({self.robots[i].arm.name}, {self.robots[j].arm.name})"
        return Scenario((self.robots[i], self.robots[j]), self.clearance, self.obstacles, label, self.source)


def robot_tables(data: Mapping[str, Any]) -> list[str]:
    """The ``robot<number>`` tables of a parsed scenario mapping, in number order."""
    return sorted((key for key in data if ROBOT_TABLE.fullmatch(key)), key=lambda key: int(key[5:]))


def parse_cell(data: Mapping[str, Any], name: str = "cell") -> Cell:
    """Validate a parsed scenario mapping of any number of arms and build the :class:`Cell`.

    Raises
    ------
    ScenarioError
        An unknown section, robots not numbered 1 to N without gaps (``robot0``, a missing number, fewer than
        two or more than :data:`MAX_ARMS`), anything a two-arm scenario refuses, or two arms that collide at
        the all-start or all-goal configuration (naming both).
    """
    tables = robot_tables(data)
    unknown = sorted(set(data) - {"schedule", "obstacle", *tables})
    if unknown:
        raise ScenarioError(
            f"the scenario: unknown section {unknown[0]!r} (allowed: schedule, obstacle, robot1 ... robotN)"
        )
    _check_numbering(tables)
    clearance, obstacles = cell_settings(data)
    robots = tuple(robot_of(data, table, obstacles) for table in tables)
    cell = Cell(robots, clearance, obstacles, name)
    for i, j in cell.pairs():
        check_ends(cell.pair(i, j), ("(every arm at s = 0)", "(every arm at s = 1)"))
    return cell


def _check_numbering(tables: list[str]) -> None:
    """Refuse robot tables not numbered 1 to N without gaps, or fewer than two or more than :data:`MAX_ARMS`."""
    numbers = [int(table[5:]) for table in tables]
    if numbers and numbers[0] == 0:
        raise ScenarioError(f"{tables[0]}: robots are numbered from 1 (robot1, robot2, ...)")
    missing = sorted(set(range(1, max(numbers, default=0) + 1)) - set(numbers))
    if missing:
        raise ScenarioError(
            f"robot{missing[0]} is missing: robots are numbered from 1 without gaps (the file has {', '.join(tables)})"
        )
    if not 2 <= len(tables) <= MAX_ARMS:
        found = ", ".join(tables) if tables else "none"
        raise ScenarioError(f"a cell holds 2 to {MAX_ARMS} robots, [robot1] to [robotN]; the file has {found}")


def bundled_cells() -> list[str]:
    """Names of the cells of more than two arms shipped with the package (``chart/scenarios/cells``), sorted."""
    return sorted(path.stem for path in _cells_folder().glob("*.toml"))


def bundled_cell_path(name: str) -> Path:
    """Path of a cell shipped with the package (``chart/scenarios/cells/NAME.toml``)."""
    path = _cells_folder() / f"{name}.toml"
    if not path.is_file():
        raise ScenarioError(f"there is no bundled cell named {name!r}; there are {', '.join(bundled_cells())}")
    return path


def _cells_folder() -> Path:
    return Path(str(resources.files("coordchart.chart") / "scenarios" / "cells"))


def load_cell(path: str | Path) -> Cell:
    """Read and validate a scenario TOML file of any number of arms.

    Raises
    ------
    ScenarioError
        As :func:`parse_cell`, or the file is missing or is not TOML.
    """
    path = Path(path)
    cell = parse_cell(read_toml(path), name=path.stem)
    return Cell(cell.robots, cell.clearance, cell.obstacles, cell.name, path.resolve())


def pair_charts(cell: Cell, columns: int = 401) -> list[tuple[tuple[int, int], CoordinationChart]]:
    """Every pair's coordination chart (robot ``i`` on s1), with its robots' numbers (from 1)."""
    return [((i + 1, j + 1), build_chart(cell.pair(i, j), columns=columns)) for i, j in cell.pairs()]


def charts_json(charts: list[tuple[tuple[int, int], CoordinationChart]]) -> dict:
    """The ``charts.json`` object: ``{"pairs": [{"robots": [i, j], "s1": [...], "intervals": [...]}, ...]}``."""
    return {"pairs": [{"robots": list(robots), **chart.to_json()} for robots, chart in charts]}
