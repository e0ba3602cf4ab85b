"""The study file: a base scenario, the keys to vary, seeds and solve options, expanded into cases.

The study is the Cartesian product of every ``[vary]`` key (and of ``seeds``,
when given); each case is keyed by a hash of its scenario content and solve
options, so a rerun solves only the missing cases.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ...chart.scenario import ROBOT_KEYS, read_toml
from ...errors import ScenarioError

#: Result columns after the varied keys, in this order (the file contract; more may follow).
RESULT_COLUMNS = (
    "status",
    "message",
    "duration",
    "lower_bound",
    "chart_lower_bound",
    "best_baseline",
    "method",
    "solve_seconds",
    "optimality_gap",
    "best_baseline_method",
    "min_clearance",
    "timing_margin",
    "case",
)
#: Columns holding floats (``None`` where a case has no value).
FLOAT_COLUMNS = (
    "duration",
    "lower_bound",
    "chart_lower_bound",
    "best_baseline",
    "solve_seconds",
    "optimality_gap",
    "min_clearance",
    "timing_margin",
)
#: Keys a study may vary in each section (deeper keys, such as ``robot1.path.blend``, must exist in the scenario).
SECTION_KEYS = {"schedule": {"clearance"}, "robot1": ROBOT_KEYS, "robot2": ROBOT_KEYS}
#: Keys of a study file.
STUDY_KEYS = {"scenario", "vary", "seeds", "solve", "length_unit"}
#: Options of the ``[solve]`` table, passed to :func:`coordchart.schedule.pipeline.solve`.
SOLVE_OPTIONS = {"dt": 1e-3, "nlp": "auto"}
#: Bumped when a stored case's content changes meaning, so old case files are not reused.
CASE_FORMAT = 2


#: The most cases a study may hold: counted from the file before any case is made (a 1e5 x 1e5 grid
#: would need gigabytes before its first solve).
MAX_CASES = 100_000


class StudyError(ValueError):
    """The study file is invalid (a key, a value or its scenario file); one sentence."""


@dataclass(frozen=True)
class Axis:
    """One varied key and its values.

    Parameters
    ----------
    key : str
        The dotted key (``"robot2.base"``), also the result column's name.
    values : tuple
        The values, each a number or a list (a point); or, for a random key,
        the draw ``{"uniform": [low, high]}`` made once per seed.
    random : bool
        Whether the values are drawn per seed rather than enumerated.
    """

    key: str
    values: tuple[Any, ...]
    random: bool = False


@dataclass(frozen=True)
class Case:
    """One scenario of the study.

    Parameters
    ----------
    index : int
        Position in the study's Cartesian product (the row order of the table).
    params : dict
        Column name -> value (numbers, lists for points, the seed).
    data : dict
        The scenario mapping with the values applied (for :func:`coordchart.chart.parse_scenario`).
    key : str
        SHA-256 hex digest of the scenario content and the solve options; names the case file.
    """

    index: int
    params: dict[str, Any]
    data: dict[str, Any] = field(repr=False)
    key: str


@dataclass(frozen=True)
class Study:
    """A parsed study file.

    Parameters
    ----------
    scenario_path : Path
        The base scenario file.
    base : dict
        Its parsed TOML mapping.
    axes : tuple of Axis
        The varied keys, in file order.
    seeds : tuple of int
        Seeds of the random draws (empty: no ``seed`` column).
    solve_options : dict
        ``dt`` (s) and ``nlp`` passed to :func:`coordchart.schedule.pipeline.solve`.
    length_unit : str
        The scenario's length unit, for figure labels only.
    """

    scenario_path: Path
    base: dict[str, Any]
    axes: tuple[Axis, ...]
    seeds: tuple[int, ...] = ()
    solve_options: dict[str, Any] = field(default_factory=lambda: dict(SOLVE_OPTIONS))
    length_unit: str = "length unit"

    @property
    def parameter_columns(self) -> list[str]:
        """The varied keys, then ``seed`` when seeds are given."""
        return [axis.key for axis in self.axes] + (["seed"] if self.seeds else [])

    @property
    def columns(self) -> list[str]:
        """Every column of the result table."""
        return self.parameter_columns + list(RESULT_COLUMNS)

    def __len__(self) -> int:
        fixed = math.prod(len(a.values) for a in self.axes if not a.random)
        return fixed * max(1, len(self.seeds))

    def cases(self) -> list[Case]:
        """Every case, in the order of the Cartesian product (last key fastest, seeds slowest)."""
        fixed = [a for a in self.axes if not a.random]
        seeds: Iterable[int | None] = self.seeds or (None,)
        cases: list[Case] = []
        for seed, combo in itertools.product(seeds, itertools.product(*(a.values for a in fixed))):
            values = dict(zip((a.key for a in fixed), combo, strict=True))
            for axis in self.axes:
                if axis.random:
                    values[axis.key] = draw(axis.values[0], axis.key, seed)
            params = {a.key: values[a.key] for a in self.axes}
            if seed is not None:
                params["seed"] = seed
            data = apply_values(self.base, values)
            cases.append(Case(len(cases), params, data, case_key(data, self.solve_options)))
        return cases


def load_study(path: str | Path) -> Study:
    """Read a study TOML file and its base scenario.

    Raises
    ------
    StudyError
        If either file is missing or not TOML, or a key or value of the study is invalid.
    """
    path = Path(path)
    data = _read_toml(path, "study")
    return parse_study(data, path.parent)


def parse_study(data: Mapping[str, Any], folder: str | Path = ".") -> Study:
    """Validate a parsed study mapping; ``scenario`` is read relative to ``folder``."""
    unknown = sorted(set(data) - STUDY_KEYS)
    if unknown:
        raise StudyError(f"the study has unknown key {unknown[0]!r} (allowed: {', '.join(sorted(STUDY_KEYS))})")
    if not isinstance(data.get("scenario"), str):
        raise StudyError('the study needs scenario = "FILE.toml", the base scenario relative to the study file')
    scenario_path = Path(folder) / data["scenario"]
    base = _read_toml(scenario_path, "scenario")
    vary = data.get("vary", {})
    if not isinstance(vary, Mapping) or not vary:
        raise StudyError("the study needs a [vary] table with at least one key")
    axes = tuple(_axis(key, spec, base) for key, spec in vary.items())
    seeds = _seeds(data.get("seeds"))
    _check_count("the study", math.prod(len(a.values) for a in axes if not a.random) * max(len(seeds), 1))
    if any(a.random for a in axes) and not seeds:
        raise StudyError("a key drawn at random ({ uniform = [low, high] }) needs seeds = N or a list of seeds")
    unit = data.get("length_unit", "length unit")
    if not isinstance(unit, str):
        raise StudyError(f'length_unit must be text such as "cm", got {_shown(unit)}')
    return Study(scenario_path, base, axes, seeds, _solve_options(data.get("solve", {})), unit)


def _read_toml(path: Path, what: str) -> dict[str, Any]:
    """The file's tables (:func:`~coordchart.chart.scenario.read_toml`: size cap, hostile TOML), or a StudyError."""
    try:
        return read_toml(path, what)
    except ScenarioError as exc:
        raise StudyError(str(exc)) from None


def _axis(key: str, spec: Any, base: Mapping[str, Any]) -> Axis:
    _check_key(key, base)
    if isinstance(spec, list):
        values = tuple(spec)
    elif isinstance(spec, Mapping) and set(spec) == {"uniform"}:
        return Axis(key, (_uniform(key, spec["uniform"]),), random=True)
    elif isinstance(spec, Mapping) and {"from", "to", "steps"} == set(spec):
        values = tuple(_range(key, spec))
    elif isinstance(spec, Mapping) and {"x", "y"} == set(spec):
        xs, ys = (_component(key, c, spec[c]) for c in "xy")
        _check_count(f"vary {key!r}", len(xs) * len(ys))
        values = tuple([x, y] for x in xs for y in ys)
    else:
        raise StudyError(
            f"vary {key!r} must be a list, a range {{ from, to, steps }}, a grid {{ x = ..., y = ... }} "
            f"or a draw {{ uniform = [low, high] }}, got {_shown(spec)}"
        )
    if not values:
        raise StudyError(f"vary {key!r} has no values")
    return Axis(key, values)


def _component(key: str, name: str, spec: Any) -> list[float]:
    if isinstance(spec, list) and spec and all(_is_number(v) for v in spec):
        return [float(v) for v in spec]
    if isinstance(spec, Mapping) and {"from", "to", "steps"} == set(spec):
        return _range(f"{key}.{name}", spec)
    raise StudyError(f"vary {key!r}: {name} must be a list of numbers or {{ from, to, steps }}, got {_shown(spec)}")


def _range(key: str, spec: Mapping[str, Any]) -> list[float]:
    start, stop, steps = spec["from"], spec["to"], spec["steps"]
    if not (_is_number(start) and _is_number(stop)) or not math.isfinite(start) or not math.isfinite(stop):
        raise StudyError(f"vary {key!r}: from and to must be finite numbers, got {_shown(spec)}")
    if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
        raise StudyError(f"vary {key!r}: steps must be a whole number >= 1, got {_shown(steps)}")
    _check_count(f"vary {key!r}", steps)
    return [float(v) for v in np.linspace(start, stop, steps)]


def _check_count(what: str, cases: int) -> None:
    """Refuse more than :data:`MAX_CASES` cases, counted before anything is allocated for them."""
    if cases > MAX_CASES:
        raise StudyError(f"{what} would make {cases} cases, more than the {MAX_CASES} a study may hold")


def _uniform(key: str, bounds: Any) -> dict[str, Any]:
    if not (isinstance(bounds, list) and len(bounds) == 2):
        raise StudyError(f"vary {key!r}: uniform must be [low, high] (numbers or points), got {_shown(bounds)}")
    low, high = (np.asarray(b, dtype=float) for b in bounds)
    if low.shape != high.shape or low.ndim > 1 or not np.all(np.isfinite([low, high])):
        raise StudyError(f"vary {key!r}: uniform must be [low, high] (numbers or points), got {_shown(bounds)}")
    return {"uniform": [low.tolist(), high.tolist()]}


def _seeds(spec: Any) -> tuple[int, ...]:
    if spec is None:
        return ()
    if isinstance(spec, int) and not isinstance(spec, bool) and spec >= 1:
        _check_count("seeds", spec)
        return tuple(range(spec))
    if isinstance(spec, list) and spec and all(isinstance(s, int) and not isinstance(s, bool) for s in spec):
        return tuple(spec)
    raise StudyError(f"seeds must be a whole number >= 1 or a list of whole numbers, got {_shown(spec)}")


def _solve_options(spec: Any) -> dict[str, Any]:
    from ..model.sampling import DT_RANGE

    if not isinstance(spec, Mapping) or set(spec) - set(SOLVE_OPTIONS):
        raise StudyError(f"[solve] may hold only {', '.join(SOLVE_OPTIONS)}, got {_shown(spec)}")
    options = {**SOLVE_OPTIONS, **spec}
    if not _is_number(options["dt"]) or not DT_RANGE[0] <= options["dt"] <= DT_RANGE[1]:
        raise StudyError(f"[solve] dt must be from {DT_RANGE[0]:g} to {DT_RANGE[1]:g} s, got {_shown(options['dt'])}")
    if options["nlp"] not in ("auto", "always", "never"):
        raise StudyError(f'[solve] nlp must be "auto", "always" or "never", got {_shown(options["nlp"])}')
    return options


def _check_key(key: str, base: Mapping[str, Any]) -> None:
    parts = key.split(".")
    if len(parts) < 2 or parts[0] not in SECTION_KEYS:
        raise StudyError(f"vary key {key!r} must be SECTION.KEY with SECTION one of {', '.join(SECTION_KEYS)}")
    if parts[1] not in SECTION_KEYS[parts[0]]:
        raise StudyError(f"vary key {key!r}: [{parts[0]}] has no key {parts[1]!r}")
    if len(parts) > 2:
        try:
            parent = _parent(base, parts)
            parent[int(parts[-1]) if isinstance(parent, list) else parts[-1]]
        except (KeyError, IndexError, TypeError, ValueError):
            raise StudyError(f"vary key {key!r} does not exist in the scenario file") from None


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def apply_values(base: Mapping[str, Any], values: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of a scenario mapping with each dotted key set (``"robot2.path.blend"``; list items by index)."""
    data = copy.deepcopy(dict(base))
    for key, value in values.items():
        parts = key.split(".")
        parent = _parent(data, parts, create=True)
        last = int(parts[-1]) if isinstance(parent, list) else parts[-1]
        parent[last] = copy.deepcopy(value)
    return data


def _parent(data: Any, parts: Sequence[str], create: bool = False) -> Any:
    node = data
    for part in parts[:-1]:
        if isinstance(node, list):
            node = node[int(part)]
        elif create:
            node = node.setdefault(part, {})
        else:
            node = node[part]
    return node


def draw(spec: Mapping[str, Any], key: str, seed: int | None) -> float | list[float]:
    """The value of a random key for a seed: uniform in ``[low, high]`` (elementwise for a point).

    The generator is seeded with ``(seed, crc32(key))``, so a draw depends on
    its seed and key only: every combination of the other keys sees the same
    draw (common random numbers), on every machine.
    """
    low, high = (np.asarray(b, dtype=float) for b in spec["uniform"])
    rng = np.random.default_rng([int(seed or 0), zlib.crc32(key.encode())])
    value = low + (high - low) * rng.random(low.shape)
    return value.tolist() if value.ndim else float(value)


def case_key(data: Mapping[str, Any], options: Mapping[str, Any]) -> str:
    """SHA-256 hex digest of a scenario mapping and the solve options (canonical JSON)."""
    from ...version import coordchart_version

    document = {"format": CASE_FORMAT, "version": coordchart_version(), "scenario": data, "solve": dict(options)}
    return hashlib.sha256(json.dumps(document, sort_keys=True, separators=(",", ":")).encode()).hexdigest()
