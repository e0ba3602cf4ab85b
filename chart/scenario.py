"""The scenario file (TOML): two arms, their designated paths, static obstacles.

:func:`load_scenario` reads and validates a file; :func:`parse_scenario` does
the same for an already-parsed mapping. Every problem raises
:class:`~coordchart.errors.ScenarioError` with one sentence naming the robot, the
key and the value.
"""

from __future__ import annotations

import math
import sys
import tomllib
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ScenarioError, ScenarioWarning
from .arm import Arm
from .paths import CartesianPath, JointPath, arc_path, line_path, polyline_path
from .types import ArrayLike, FloatArray
from .virtual import (
    Obstacle,
    VirtualObstacle,
    disc_obstacle,
    links_obstacle,
    point_obstacle,
    polygon_obstacle,
    segment_obstacle,
)

ROBOTS = ("robot1", "robot2")
ROBOT_KEYS = {
    "base",
    "heading",
    "links",
    "radius",
    "elbow",
    "velocity_limit",
    "acceleration_limit",
    "jerk_limit",
    "joint_limits",
    "joint_names",
    "path",
}
PATH_KEYS = {"line": {"start", "end"}, "arc": {"start", "via", "end"}, "polyline": {"points", "blend"}}
OBSTACLE_KEYS = {"point": {"at"}, "segment": {"start", "end"}, "polygon": {"points"}, "disc": {"centre", "radius"}}
#: Samples of ``s`` used to check joint limits and static obstacles along a path.
CHECK_SAMPLES = 2001
#: The most parts a dotted key may have (``a.b.c``: 3); deeper keys are refused before TOML parses them.
MAX_KEY_PARTS = 16
#: The joint limits a scenario may give, (low, high, unit) per key: beyond them the time laws leave the range in
#: which they are computed and verified to the last step (a millisecond motion of a 1e6 rad/s arm, or one that
#: takes hours).
LIMIT_RANGES = {
    "velocity_limit": (1e-3, 1e4, "rad/s"),
    "acceleration_limit": (1e-3, 1e8, "rad/s^2"),
    "jerk_limit": (1e-3, 1e12, "rad/s^3"),
}
#: Link-surface gaps within this share of the longer arm's reach of zero count as touching, not as a
#: collision (:attr:`Scenario.contact_tolerance`).
CONTACT_TOLERANCE_PER_REACH = 1e-9
#: Largest scenario file read, bytes (1 MiB). Scenarios take a few kB; the cap refuses devices
#: such as /dev/zero and runaway files before they fill the memory.
MAX_FILE_BYTES = 2**20
#: Largest magnitude of any coordinate, length, radius, clearance or blend, length unit. Far
#: beyond any cell in any unit, and squares of lengths stay exact enough for the chart.
MAX_LENGTH = 1e6
#: Largest magnitude of a heading, rad: larger ones make every angle lose its precision.
MAX_HEADING = 1e3
#: Most sharp corners (a polyline with ``blend = 0``) on one path. The arm rests at each, and each is
#: a time law of its own; a CAD path of thousands of points wants a blend radius instead.
MAX_SHARP_CORNERS = 200
#: Longest text of a value quoted in a message; longer ones are cut.
SHOWN_CHARACTERS = 60


@dataclass(frozen=True)
class Scenario:
    """A validated two-arm cell.

    Parameters
    ----------
    robots : tuple of JointPath
        Robot 1 and robot 2, each an arm on its designated path.
    clearance : float
        Extra distance kept between link surfaces, length unit.
    obstacles : tuple of Obstacle
        Static obstacles both designated paths were checked against.
    name : str
        Label for plots and reports (the file stem).
    source : Path or None
        The absolute path of the file it was loaded from (``summary.json``'s ``scenario_path``); ``None``
        when built from data.
    """

    robots: tuple[JointPath, JointPath]
    clearance: float = 0.0
    obstacles: tuple[Obstacle, ...] = ()
    name: str = "scenario"
    source: Path | None = None

    @property
    def arms(self) -> tuple[Arm, Arm]:
        """The two arms."""
        return self.robots[0].arm, self.robots[1].arm

    @property
    def safe_distance(self) -> float:
        """Least allowed distance between link centre lines: both radii plus the clearance."""
        return self.arms[0].radius + self.arms[1].radius + self.clearance

    @property
    def contact_tolerance(self) -> float:
        """Link-surface gaps within this of zero count as touching, length unit.

        :data:`CONTACT_TOLERANCE_PER_REACH` of the longer arm's reach
        (``l1 + l2``): far above the round-off of the link geometry (about
        1e-15 of the reach) and far below the standoff every returned schedule
        keeps (1e-5 of the reach at most), so whether arms at rest touch or
        collide never depends on the last bits of the arithmetic.
        """
        return CONTACT_TOLERANCE_PER_REACH * max(sum(arm.links) for arm in self.arms)

    def slack(self, s1: ArrayLike, s2: ArrayLike) -> FloatArray:
        """Signed gap between link surfaces minus the clearance at ``(s1, s2)`` (broadcast), length unit.

        Negative where the arms collide, also with zero safe distance: where
        link centre lines cross it is minus the penetration depth (see
        :func:`~coordchart.chart.geometry.signed_segment_distance`), not 0. Computed as
        robot 2's end-effector against the virtual obstacle of robot 1's
        grown links.
        """
        s1, s2 = np.broadcast_arrays(np.asarray(s1, dtype=float), np.asarray(s2, dtype=float))
        q1 = self.robots[0].positions(s1.ravel())
        q2 = self.robots[1].positions(s2.ravel())
        arm1, arm2 = self.arms
        obstacle = links_obstacle(arm1, q1, arm1.radius + self.clearance)
        return VirtualObstacle(arm2, obstacle).gap_at_joints(q2).reshape(s1.shape)

    def swapped(self) -> Scenario:
        """The same cell with robot 1 and robot 2 exchanged."""
        return replace(self, robots=(self.robots[1], self.robots[0]), name=self.name + "_swapped")


def default_scenario_path() -> Path:
    """The built-in default scenario file (``transit_a.toml``)."""
    return bundled_scenario_path("transit_a")


def bundled_scenario_path(name: str) -> Path:
    """Path of a scenario shipped with the package (``chart/scenarios/NAME.toml``)."""
    path = Path(str(resources.files("coordchart.chart") / "scenarios" / f"{name}.toml"))
    if not path.is_file():
        raise ScenarioError(f"there is no bundled scenario named {name!r}; there are {', '.join(bundled_scenarios())}")
    return path


def bundled_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package, sorted."""
    return sorted(p.stem for p in Path(str(resources.files("coordchart.chart") / "scenarios")).glob("*.toml"))


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file.

    Raises
    ------
    ScenarioError
        If the file is missing, is not TOML, or is invalid (see SCENARIO.md).
    """
    path = Path(path)
    data = read_toml(path)
    return replace(parse_scenario(data, name=path.stem), source=path.resolve())


def read_toml(path: Path, what: str = "scenario") -> dict[str, Any]:
    """A TOML file's tables, every way a hostile file can fail turned into one sentence.

    Parameters
    ----------
    path : Path
    what : str
        What the file is, for the messages (``"scenario"``, ``"study"``).

    Raises
    ------
    ScenarioError
        Missing, unreadable, over :data:`MAX_FILE_BYTES`, or not TOML (nested too deep, an integer too long).
    """
    try:
        text = _read_text(path, what)
    except FileNotFoundError:
        raise ScenarioError(f"{what} file {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{what} file {str(path)!r} cannot be read: {exc}") from None
    parts = _most_key_parts(text)
    if parts > MAX_KEY_PARTS:
        raise ScenarioError(
            f"{what} file {str(path)!r} has a dotted key of {parts} parts, more than the {MAX_KEY_PARTS} allowed"
        )
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        reason = str(exc)
    except RecursionError:
        reason = "its arrays or tables nest too deep"
    except ValueError as exc:
        # tomllib lets int() refuse an integer of more than 4300 digits with a plain ValueError.
        reason = str(exc).split(";")[0]
    raise ScenarioError(f"{what} file {str(path)!r} is not valid TOML: {reason}")


def _most_key_parts(text: str) -> int:
    """The most parts of a dotted key on any line (``a.b.c = 1``: 3), counted before TOML is parsed.

    tomllib takes time and memory superlinear in the parts of one dotted key; a
    scenario's deepest key has two (``robot2.base`` in a study).
    """
    keys = (line.split("=", 1)[0] for line in text.splitlines() if "=" in line)
    return max((key.count(".") + 1 for key in keys), default=0)


def _read_text(path: Path, what: str) -> str:
    """The file's text, read no further than :data:`MAX_FILE_BYTES` (UTF-8, a byte-order mark allowed).

    Only a regular file is read: a FIFO or a device would block or never end.
    """
    if path.exists() and not path.is_file():
        raise ScenarioError(f"{what} file {str(path)!r} is not a regular file")
    with path.open("rb") as stream:
        raw = stream.read(MAX_FILE_BYTES + 1)
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(
            f"{what} file {str(path)!r} is larger than {MAX_FILE_BYTES} bytes (1 MiB), the most a {what} may take"
        )
    return raw.decode("utf-8-sig")


def parse_scenario(data: Mapping[str, Any], name: str = "scenario") -> Scenario:
    """Validate a parsed scenario mapping and build the :class:`Scenario`."""
    if "robot3" in data:
        raise ScenarioError(
            "the scenario has more than two robots ([robot3]): a two-arm scenario has [robot1] and [robot2]; "
            "coordchart.chart.cell.load_cell reads a cell of more (coordchart check and chart take it)"
        )
    _reject_unknown("the scenario", "section", data, {"schedule", "robot1", "robot2", "obstacle"})
    clearance, obstacles = cell_settings(data)
    robots = tuple(robot_of(data, robot, obstacles) for robot in ROBOTS)
    scenario = Scenario((robots[0], robots[1]), clearance, obstacles, name)
    check_ends(scenario)
    return scenario


def cell_settings(data: Mapping[str, Any]) -> tuple[float, tuple[Obstacle, ...]]:
    """The ``[schedule]`` clearance and the static obstacles of a parsed scenario mapping, validated."""
    settings = _table(data, "schedule", "the scenario", required=False)
    _reject_unknown("[schedule]", "key", settings, {"clearance"})
    clearance = _number(settings, "clearance", "[schedule]", default=0.0, minimum=0.0, bound=MAX_LENGTH)
    return clearance, tuple(_obstacle(entry, k + 1) for k, entry in enumerate(_obstacle_list(data)))


def robot_of(data: Mapping[str, Any], robot: str, obstacles: tuple[Obstacle, ...]) -> JointPath:
    """Table ``robot`` of a parsed scenario mapping as an arm on its path, validated against the obstacles."""
    joint_path = _robot(_table(data, robot, "the scenario"), robot)
    _check_obstacles(joint_path, obstacles)
    return joint_path


def _robot(table: Mapping[str, Any], robot: str) -> JointPath:
    _reject_unknown(robot, "key", table, ROBOT_KEYS)
    arm = Arm(
        name=robot,
        base=_vector(table, "base", robot, bound=MAX_LENGTH),
        links=_vector(table, "links", robot, positive=True, bound=MAX_LENGTH),
        heading=_heading(table, robot),
        radius=_number(table, "radius", robot, default=0.0, minimum=0.0, bound=MAX_LENGTH),
        elbow=_elbow(table, robot),
        velocity_limit=_limit(table, "velocity_limit", robot),
        acceleration_limit=_limit(table, "acceleration_limit", robot),
        jerk_limit=_limit(table, "jerk_limit", robot) if "jerk_limit" in table else None,
        joint_limits=_joint_limits(table, robot),
        joint_names=_joint_names(table, robot),
    )
    path = _path(table, robot)
    _check_reach(arm, path)
    joint_path = JointPath(arm, path)
    _check_joint_limits(joint_path)
    return joint_path


def _path(table: Mapping[str, Any], robot: str) -> CartesianPath:
    spec = _table(table, "path", robot)
    kind = spec.get("type")
    if not isinstance(kind, str) or kind not in PATH_KEYS:
        raise ScenarioError(f"{robot}: key 'path.type' must be one of {sorted(PATH_KEYS)}, got {_shown(kind)}")
    _reject_unknown(f"{robot} path", "key", spec, PATH_KEYS[kind] | {"type"})
    where = f"{robot}: key 'path"
    try:
        if kind == "line":
            start, end = (_vector(spec, key, robot, prefix="path.", bound=MAX_LENGTH) for key in ("start", "end"))
            if start == end:
                raise ScenarioError(f"{where}' has zero length: start and end are both {list(start)}")
            return line_path(start, end)
        if kind == "arc":
            return arc_path(
                *(_vector(spec, key, robot, prefix="path.", bound=MAX_LENGTH) for key in ("start", "via", "end"))
            )
        points = _points(spec, "points", robot, minimum=2, prefix="path.")
        blend = _number(spec, "blend", robot, default=0.0, minimum=0.0, prefix="path.", bound=MAX_LENGTH)
        path = polyline_path(points, blend)
        if len(path.corners) > MAX_SHARP_CORNERS:
            raise ScenarioError(
                f"{where}.points' has {len(path.corners)} sharp corners (blend = 0), more than the "
                f"{MAX_SHARP_CORNERS} planned: the arm rests at each; give 'path.blend' a radius"
            )
        return path
    except ValueError as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise ScenarioError(f"{where}' ({kind}) is invalid: {exc}") from None


def _check_reach(arm: Arm, path: CartesianPath) -> None:
    inner, outer = arm.reach
    lo, hi = path.radius_range(arm.base_array)
    if inner < lo and hi < outer:
        return
    s = np.linspace(0.0, 1.0, CHECK_SAMPLES)
    radius = np.hypot(*(path.points(s) - arm.base_array).T)
    bad = np.flatnonzero((radius <= inner) | (radius >= outer))
    k = int(bad[0]) if bad.size else int(np.argmin(radius) if lo <= inner else np.argmax(radius))
    point = path.points(s[k : k + 1])[0]
    raise ScenarioError(
        f"{arm.name}: key 'path' leaves the arm's reach at s = {s[k]:.4f}, point ({point[0]:.4g}, {point[1]:.4g}) "
        f"is {radius[k]:.4g} from the base, reach is the open annulus ({inner:.4g}, {outer:.4g})"
    )


def _check_joint_limits(joint_path: JointPath) -> None:
    limits = joint_path.arm.joint_limits
    if limits is None:
        return
    s = np.linspace(0.0, 1.0, CHECK_SAMPLES)
    q = joint_path.positions(s)
    for j, (lo, hi) in enumerate(limits):
        bad = np.flatnonzero((q[:, j] < lo) | (q[:, j] > hi))
        if bad.size:
            k = int(bad[0])
            raise ScenarioError(
                f"{joint_path.arm.name}: key 'joint_limits' [{lo}, {hi}] of joint {j + 1} is violated at "
                f"s = {s[k]:.4f}, where q{j + 1} = {q[k, j]:.6g} rad"
            )


def _check_obstacles(robot: JointPath, obstacles: tuple[Obstacle, ...]) -> None:
    if not obstacles:
        return
    s = np.linspace(0.0, 1.0, CHECK_SAMPLES)
    q = robot.positions(s)
    for k, obstacle in enumerate(obstacles):
        hits = VirtualObstacle(robot.arm, obstacle).gap_at_joints(q) < 0.0
        if hits.any():
            lo, hi = s[np.flatnonzero(hits)[[0, -1]]]
            raise ScenarioError(
                f"{robot.arm.name}: key 'path' hits obstacle {k + 1} ({obstacle.kind}) for s in [{lo:.4f}, {hi:.4f}]"
            )


def check_ends(scenario: Scenario, labels: tuple[str, str] = ("(s1, s2) = (0, 0)", "(s1, s2) = (1, 1)")) -> None:
    """Refuse two arms that collide at their start or their goal (``labels`` say where, for the message).

    Raises
    ------
    ScenarioError
        Naming both robots.
    """
    first, second = (arm.name for arm in scenario.arms)
    for label, s in (("start " + labels[0], 0.0), ("goal " + labels[1], 1.0)):
        slack = float(scenario.slack(s, s))
        if slack < -scenario.contact_tolerance:
            gap = slack + scenario.clearance
            apart = f"are {gap:.4g} apart" if gap >= 0.0 else f"overlap by {-gap:.4g}"
            raise ScenarioError(
                f"{first} and {second} collide at the {label}: their link surfaces {apart}, "
                f"key 'clearance' asks for {scenario.clearance:.4g}"
            )


def _obstacle_list(data: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    entries = data.get("obstacle", [])
    if not isinstance(entries, list) or not all(isinstance(e, Mapping) for e in entries):
        raise ScenarioError(
            f"the scenario: key 'obstacle' must be a list of tables ([[obstacle]]), got {_shown(entries)}"
        )
    return entries


def _obstacle(entry: Mapping[str, Any], number: int) -> Obstacle:
    where = f"obstacle {number}"
    kind = entry.get("type")
    if not isinstance(kind, str) or kind not in OBSTACLE_KEYS:
        raise ScenarioError(f"{where}: key 'type' must be one of {sorted(OBSTACLE_KEYS)}, got {_shown(kind)}")
    _reject_unknown(where, "key", entry, OBSTACLE_KEYS[kind] | {"type"})
    if kind == "point":
        return point_obstacle(_vector(entry, "at", where, bound=MAX_LENGTH))
    if kind == "segment":
        return segment_obstacle(*(_vector(entry, key, where, bound=MAX_LENGTH) for key in ("start", "end")))
    if kind == "disc":
        radius = _number(entry, "radius", where, positive=True, bound=MAX_LENGTH)
        return disc_obstacle(_vector(entry, "centre", where, bound=MAX_LENGTH), radius)
    return polygon_obstacle(_points(entry, "points", where, minimum=3))


def _reject_unknown(where: str, what: str, table: Mapping[str, Any], allowed: set[str]) -> None:
    unknown = sorted(set(table) - allowed, key=str)
    if unknown:
        raise ScenarioError(f"{where}: unknown {what} {_shown(unknown[0])} (allowed: {', '.join(sorted(allowed))})")


def _table(data: Mapping[str, Any], key: str, where: str, required: bool = True) -> Mapping[str, Any]:
    if key not in data:
        if required:
            raise ScenarioError(f"{where}: key {key!r} is missing")
        return {}
    value = data[key]
    if not isinstance(value, Mapping):
        raise ScenarioError(f"{where}: key {key!r} must be a table, got {_shown(value)}")
    return value


def _is_number(value: Any) -> bool:
    """Whether ``value`` is an int (of any size: :func:`_check_bound` refuses huge ones) or a finite float."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    return isinstance(value, int) or math.isfinite(value)


def _shown(value: Any) -> str:
    """A file's value for a message, cut to :data:`SHOWN_CHARACTERS` (a file may hold huge values)."""
    try:
        text = _text(value)
    except RecursionError:
        return "a list nested too deep to show"
    return text if len(text) <= SHOWN_CHARACTERS else f"{text[: SHOWN_CHARACTERS - 20]}... ({len(text)} characters)"


def _text(value: Any) -> str:
    """``repr``, but integers too long to read (inside lists too) are named by their number of digits."""
    if isinstance(value, list):
        return "[" + ", ".join(map(_text, value)) + "]"
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10**SHOWN_CHARACTERS:
        try:
            return f"an integer of {len(str(abs(value)))} digits"
        except ValueError:  # beyond Python's limit on converting integers to text
            return "an integer of more than 4300 digits"
    return repr(value)


def _check_bound(value: Any, label: str, bound: float = sys.float_info.max) -> None:
    """Refuse a number, or nested lists of them, beyond ``bound`` in magnitude (``label``: ``"robot1: key 'links'"``).

    Compares exactly, so an int too large for a float is refused here rather
    than overflowing later; the default bound is the largest float.
    """
    numbers = [value]
    while any(isinstance(v, list) for v in numbers):
        numbers = [w for v in numbers for w in (v if isinstance(v, list) else [v])]
    if any(abs(v) > bound for v in numbers):
        raise ScenarioError(f"{label} must not exceed {bound:g} in magnitude, got {_shown(value)}")


def _number(
    table: Mapping[str, Any],
    key: str,
    where: str,
    default: float | None = None,
    minimum: float | None = None,
    positive: bool = False,
    prefix: str = "",
    bound: float = sys.float_info.max,
) -> float:
    if key not in table:
        if default is None:
            raise ScenarioError(f"{where}: key '{prefix}{key}' is missing")
        return default
    value = table[key]
    if not _is_number(value):
        raise ScenarioError(f"{where}: key '{prefix}{key}' must be a finite number, got {_shown(value)}")
    _check_bound(value, f"{where}: key '{prefix}{key}'", bound)
    if positive and value <= 0:
        raise ScenarioError(f"{where}: key '{prefix}{key}' must be positive, got {_shown(value)}")
    if minimum is not None and value < minimum:
        raise ScenarioError(f"{where}: key '{prefix}{key}' must be >= {minimum}, got {_shown(value)}")
    return float(value)


def _vector(
    table: Mapping[str, Any],
    key: str,
    where: str,
    positive: bool = False,
    prefix: str = "",
    bound: float = sys.float_info.max,
) -> tuple[float, float]:
    if key not in table:
        raise ScenarioError(f"{where}: key '{prefix}{key}' is missing")
    value = table[key]
    if not (isinstance(value, list) and len(value) == 2 and all(_is_number(v) for v in value)):
        raise ScenarioError(f"{where}: key '{prefix}{key}' must be two finite numbers, got {_shown(value)}")
    _check_bound(value, f"{where}: key '{prefix}{key}'", bound)
    if positive and min(value) <= 0:
        raise ScenarioError(f"{where}: key '{prefix}{key}' must be positive, got {_shown(value)}")
    return float(value[0]), float(value[1])


def _limit(table: Mapping[str, Any], key: str, robot: str) -> tuple[float, float]:
    """A joint limit pair within its :data:`LIMIT_RANGES` (a one-sentence error naming robot, key and value)."""
    low, high, unit = LIMIT_RANGES[key]
    value = _vector(table, key, robot, positive=True)
    if not all(low <= v <= high for v in value):
        raise ScenarioError(
            f"{robot}: key '{key}' must lie between {low:g} and {high:g} {unit}, got {_shown(table[key])}"
        )
    return value


def _points(table: Mapping[str, Any], key: str, where: str, minimum: int, prefix: str = "") -> FloatArray:
    value = table.get(key)
    if not (
        isinstance(value, list)
        and len(value) >= minimum
        and all(isinstance(p, list) and len(p) == 2 and all(_is_number(v) for v in p) for p in value)
    ):
        raise ScenarioError(
            f"{where}: key '{prefix}{key}' must be a list of at least {minimum} [x, y] pairs of finite numbers, "
            f"got {_shown(value)}"
        )
    _check_bound(value, f"{where}: key '{prefix}{key}'", MAX_LENGTH)
    return np.asarray(value, dtype=float)


def _elbow(table: Mapping[str, Any], robot: str) -> int:
    value = table.get("elbow", -1)
    # -1.0 and 1.0 are the same branches: the contract names a branch by its sign, and TOML writers differ.
    if isinstance(value, bool) or not _is_number(value) or value not in (-1, 1):
        raise ScenarioError(f"{robot}: key 'elbow' must be -1 or +1, got {_shown(value)}")
    return int(value)


def _heading(table: Mapping[str, Any], robot: str) -> float:
    heading = _number(table, "heading", robot, default=0.0, bound=MAX_HEADING)
    if abs(heading) > 2.0 * math.pi:
        warnings.warn(
            f"{robot}: key 'heading' is {heading:g} rad, more than a full turn: headings are in radians, not degrees",
            ScenarioWarning,
            stacklevel=2,
        )
    return heading


def _joint_limits(table: Mapping[str, Any], robot: str) -> tuple[tuple[float, float], tuple[float, float]] | None:
    if "joint_limits" not in table:
        return None
    value = table["joint_limits"]
    ok = (
        isinstance(value, list)
        and len(value) == 2
        and all(isinstance(p, list) and len(p) == 2 and all(_is_number(v) for v in p) and p[0] < p[1] for p in value)
    )
    if not ok:
        raise ScenarioError(
            f"{robot}: key 'joint_limits' must be [[lo1, hi1], [lo2, hi2]] with lo < hi, got {_shown(value)}"
        )
    _check_bound(value, f"{robot}: key 'joint_limits'")
    return (float(value[0][0]), float(value[0][1])), (float(value[1][0]), float(value[1][1]))


def _joint_names(table: Mapping[str, Any], robot: str) -> tuple[str, ...]:
    """The optional ``joint_names`` (two distinct names with a visible character), or ``()`` for the default."""
    if "joint_names" not in table:
        return ()
    value = table["joint_names"]
    ok = (
        isinstance(value, list)
        and len(value) == 2
        and all(isinstance(name, str) and name.strip() and name.isprintable() for name in value)
        and value[0] != value[1]
    )
    if not ok:
        raise ScenarioError(
            f"{robot}: key 'joint_names' must be two distinct non-empty names of printable characters, "
            f"got {_shown(value)}"
        )
    return value[0], value[1]
