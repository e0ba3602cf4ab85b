"""Cell studies: many solves of one scenario with some keys varied, locally or on a cluster.

A study file names a base scenario and the keys to vary (see README.md, "Cell
studies")::

    scenario = "swap_a.toml"            # relative to the study file
    [vary]
    "robot2.base" = [[55.0, 0.0], [60.0, 0.0], [65.0, 0.0]]
    "schedule.clearance" = { from = 0.5, to = 2.0, steps = 4 }

The study is the Cartesian product of every ``[vary]`` key (and of ``seeds``,
when given). :func:`run_study` solves each case on any
:class:`concurrent.futures.Executor` (local processes by default, a Dask
cluster through ``Client.get_executor()``), stores each finished case at once
under ``DIR/cases/`` (keyed by a hash of its scenario content, so a rerun
solves only the missing cases), and writes one table,
``DIR/results.parquet`` and ``DIR/results.csv``, one row per case. An invalid
or deadlocked case is a row with its reason, never a crash of the study.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import itertools
import json
import math
import os
import signal
import sys
import time
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
from coordchart.chart.errors import NoCoordinationError, PlanningError, ScenarioError
from coordchart.chart.scenario import ROBOT_KEYS, parse_scenario, read_toml
from coordchart.schedule.export import Writer, commit_all, json_writer, text_writer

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
#: Options of the ``[solve]`` table, passed to :func:`coordchart.schedule.solve`.
SOLVE_OPTIONS = {"dt": 1e-3, "nlp": "auto"}
#: Bumped when a stored case's content changes meaning, so old case files are not reused.
CASE_FORMAT = 2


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
        ``dt`` (s) and ``nlp`` passed to :func:`coordchart.schedule.solve`.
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


# ---------------------------------------------------------------------------------------------- the study file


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
    return [float(v) for v in np.linspace(start, stop, steps)]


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
        return tuple(range(spec))
    if isinstance(spec, list) and spec and all(isinstance(s, int) and not isinstance(s, bool) for s in spec):
        return tuple(spec)
    raise StudyError(f"seeds must be a whole number >= 1 or a list of whole numbers, got {_shown(spec)}")


def _solve_options(spec: Any) -> dict[str, Any]:
    from coordchart.schedule.solve import DT_RANGE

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


# --------------------------------------------------------------------------------------------------- the cases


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
    from coordchart.schedule.result import coordchart_version

    document = {"format": CASE_FORMAT, "version": coordchart_version(), "scenario": data, "solve": dict(options)}
    return hashlib.sha256(json.dumps(document, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def solve_case(data: Mapping[str, Any], options: Mapping[str, Any]) -> dict[str, Any]:
    """Solve one scenario mapping and return its result columns (never raises for a bad case).

    Parameters
    ----------
    data : mapping
        The scenario mapping.
    options : mapping
        ``dt`` (s) and ``nlp`` for :func:`coordchart.schedule.solve`.

    Returns
    -------
    dict
        The :data:`RESULT_COLUMNS` but ``case``: durations in s, ``None`` where a case has no value.
    """
    from coordchart.schedule.solve import solve

    row: dict[str, Any] = dict.fromkeys(RESULT_COLUMNS[:-1])
    started = time.perf_counter()
    try:
        result = solve(parse_scenario(data, name="case"), dt=options["dt"], nlp=options["nlp"])
        row.update(_result_columns(result))
    except ScenarioError as exc:
        row.update(status="invalid", message=str(exc))
    except NoCoordinationError as exc:
        row.update(status="no_coordination", message=str(exc))
    except PlanningError as exc:
        row.update(status="failed", message=str(exc))
    except Exception as exc:  # a study records every failure as a row rather than losing the other cases
        row.update(status="error", message=f"{type(exc).__name__}: {exc}")
    row["solve_seconds"] = time.perf_counter() - started
    return row


def _result_columns(result: Any) -> dict[str, Any]:
    summary = result.summary()
    baselines = [(d, name) for name, d in summary["baselines"].items() if d is not None]
    best, best_name = min(baselines) if baselines else (None, None)
    return {
        "status": "ok",
        "message": "",
        "duration": summary["duration"],
        "lower_bound": summary["lower_bound"],
        "chart_lower_bound": summary["chart_lower_bound"],
        "best_baseline": best,
        "method": summary["method"],
        "optimality_gap": summary["optimality_gap"],
        "best_baseline_method": best_name,
        "min_clearance": float(summary["min_clearance"]),
        # Seconds each arm may run off its plan; infinite (null in the files) where no timing can collide.
        "timing_margin": summary["timing_margin"],
    }


# ------------------------------------------------------------------------------------------------ running them


@dataclass
class StudyResult:
    """The rows of a finished study.

    Parameters
    ----------
    study : Study
    rows : list of dict
        One per case, in case order; keys are :attr:`Study.columns`.
    solved : int
        Cases solved by this run (the others were read from ``DIR/cases``).
    written : list of Path
        Files written (the tables and figures), empty without an output folder.
    """

    study: Study
    rows: list[dict[str, Any]]
    solved: int
    written: list[Path] = field(default_factory=list)

    def column(self, name: str) -> list[Any]:
        """One column's values, in case order."""
        return [row[name] for row in self.rows]

    def counts(self) -> dict[str, int]:
        """How many rows have each status."""
        counts: dict[str, int] = {}
        for status in self.column("status"):
            counts[status] = counts.get(status, 0) + 1
        return counts


def run_study(
    study: Study | str | Path,
    out: str | Path | None = None,
    executor: Executor | None = None,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    figures: bool = True,
) -> StudyResult:
    """Solve every case of a study that is not stored yet, and write the table.

    Parameters
    ----------
    study : Study or path
        A study, or the path of its TOML file.
    out : path, optional
        Output folder: ``cases/`` (one JSON file per finished case, written as
        soon as it is done), ``results.parquet``, ``results.csv`` and the
        figures. Without it nothing is stored or written.
    executor : concurrent.futures.Executor, optional
        Where the cases run (a ``ProcessPoolExecutor``, a Dask
        ``Client.get_executor()``, ...). Default: a process pool of ``workers``.
    workers : int, optional
        Processes of the default pool (default: the CPU count). Ignored with ``executor``.
    progress : callable, optional
        Called as ``progress(done, total)`` after each case.
    figures : bool
        Whether to draw the heat map / line plot into ``out``.

    Returns
    -------
    StudyResult
    """
    if not isinstance(study, Study):
        study = load_study(study)
    cases = study.cases()
    store = CaseStore(Path(out) / "cases") if out is not None else None
    stored = {c.index: store.load(c) for c in cases} if store else {}
    rows: dict[int, dict[str, Any]] = {k: v for k, v in stored.items() if v is not None}
    missing = [c for c in cases if c.index not in rows]
    report = progress or (lambda done, total: None)
    report(len(rows), len(cases))
    for case, row in _solve_all(missing, study.solve_options, executor, workers):
        rows[case.index] = row
        if store:
            store.save(case, row)
        report(len(rows), len(cases))
    ordered = [_table_row(study, case, rows[case.index]) for case in cases]
    result = StudyResult(study, ordered, len(missing))
    if out is not None:
        files = table_outputs(result, Path(out))
        if figures:
            from coordchart.schedule.study_plots import FIGURES, figure_outputs

            files += figure_outputs(result, Path(out), study.length_unit)
        # Tables and figures in one commit; a figure this study's shape does not draw goes with it.
        result.written = commit_all(files, stale=[Path(out) / name for name in FIGURES] if figures else [])
    return result


def _solve_all(
    cases: list[Case], options: Mapping[str, Any], executor: Executor | None, workers: int | None
) -> Iterable[tuple[Case, dict[str, Any]]]:
    """Yield ``(case, row)`` as each case finishes, on the executor (or a new process pool).

    On an interruption the waiting cases are cancelled and the call returns at
    once; the default pool's workers ignore Ctrl-C, finish their case and exit.
    """
    if not cases:
        return
    own = executor is None
    pool: Executor = (
        ProcessPoolExecutor(workers or os.cpu_count() or 1, initializer=_ignore_interrupts)
        if executor is None
        else executor
    )
    futures: dict[Future, Case] = {pool.submit(solve_case, c.data, dict(options)): c for c in cases}
    try:
        for future in as_completed(futures):
            yield futures[future], future.result()
    finally:
        for future in futures:
            future.cancel()
        if own:
            pool.shutdown(wait=False, cancel_futures=True)


def _ignore_interrupts() -> None:
    """Worker initializer: Ctrl-C reaches the whole process group, and only the parent should handle it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _table_row(study: Study, case: Case, row: Mapping[str, Any]) -> dict[str, Any]:
    table = {name: case.params[name] for name in study.parameter_columns}
    table.update({name: row.get(name) for name in RESULT_COLUMNS})
    table["case"] = case.key[:16]
    return table


class CaseStore:
    """Finished cases, one JSON file each (``FOLDER/KEY16.json``), written atomically.

    Parameters
    ----------
    folder : Path
    """

    def __init__(self, folder: Path) -> None:
        self.folder = folder

    def path(self, case: Case) -> Path:
        """The file of a case (the first 16 hex digits of its key)."""
        return self.folder / f"{case.key[:16]}.json"

    def load(self, case: Case) -> dict[str, Any] | None:
        """The stored row of a case, or ``None`` if it is not stored (or is unreadable or from another key)."""
        try:
            document = json.loads(self.path(case).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        if not isinstance(document, dict) or document.get("key") != case.key:
            return None
        return document.get("row")

    def save(self, case: Case, row: Mapping[str, Any]) -> Path:
        """Store a finished case (a temporary file renamed into place)."""
        document = {"key": case.key, "params": case.params, "row": dict(row)}
        return commit_all([(self.path(case), json_writer(document))])[0]


# ---------------------------------------------------------------------------------------------------- the table


def table_outputs(result: StudyResult, out: Path) -> list[tuple[Path, Writer]]:
    """The results table (Parquet and CSV), writers for :func:`~coordchart.schedule.export.commit_all`."""
    import pyarrow.parquet as pq

    table = to_arrow(result)
    return [
        (out / "results.parquet", lambda handle: pq.write_table(table, handle)),
        (out / "results.csv", _csv_writer(result)),
    ]


def to_arrow(result: StudyResult):
    """The rows as a ``pyarrow.Table``: list values as JSON text, floats with nulls, ``seed`` as int64."""
    import pyarrow as pa

    columns = {}
    for name in result.study.columns:
        values = [cell_value(v) for v in result.column(name)]
        columns[name] = pa.array(values, type=_arrow_type(name, values))
    return pa.table(columns)


def _arrow_type(name: str, values: list[Any]):
    import pyarrow as pa

    if name in FLOAT_COLUMNS:
        return pa.float64()
    if name == "seed":
        return pa.int64()
    if all(v is None or _is_number(v) for v in values):
        return pa.float64()
    return pa.string()


def cell_value(value: Any) -> Any:
    """A table cell: lists as JSON text, NaN as ``None``, other values unchanged."""
    if isinstance(value, (list, tuple)):
        return json.dumps(value)
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _csv_writer(result: StudyResult) -> Writer:
    def write(handle: IO[str]) -> None:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(result.study.columns)
        for row in result.rows:
            writer.writerow(_csv_cell(cell_value(row[name])) for name in result.study.columns)

    return text_writer(write)


def _csv_cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def read_csv(path: str | Path) -> list[dict[str, str]]:
    """The rows of a ``results.csv`` as text (for comparing runs)."""
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


# -------------------------------------------------------------------------------------------------- progress


class Progress:
    """A one-line progress counter on a stream: done / total, rate and time left.

    Parameters
    ----------
    stream : text stream
        Default ``sys.stderr``.
    """

    def __init__(self, stream: IO[str] | None = None) -> None:
        self.stream = stream or sys.stderr
        self.started = time.perf_counter()
        self.first: int | None = None

    def __call__(self, done: int, total: int) -> None:
        if self.first is None:
            self.first, self.started = done, time.perf_counter()
        elapsed = time.perf_counter() - self.started
        rate = (done - self.first) / elapsed if elapsed > 0 else 0.0
        left = f"{(total - done) / rate:6.0f} s left" if rate > 0 else "       "
        filled = int(30 * done / max(total, 1))
        self.stream.write(f"\r[{'#' * filled}{'.' * (30 - filled)}] {done}/{total} cases  {rate:5.2f} cases/s  {left}")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()
