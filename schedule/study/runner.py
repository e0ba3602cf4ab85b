"""Cell studies: many solves of one scenario with some keys varied, locally or on a cluster.

A study file names a base scenario and the keys to vary (see docs/studies.md)::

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

import os
import signal
import sys
import time
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import IO, Any

from ...chart.scenario import parse_scenario
from ...errors import NoCoordinationError, PlanningError, ScenarioError
from ..io.files import commit_all
from .spec import RESULT_COLUMNS, Case, Study, load_study
from .store import CaseStore, StudyResult, table_outputs


def solve_case(data: Mapping[str, Any], options: Mapping[str, Any]) -> dict[str, Any]:
    """Solve one scenario mapping and return its result columns (never raises for a bad case).

    Parameters
    ----------
    data : mapping
        The scenario mapping.
    options : mapping
        ``dt`` (s) and ``nlp`` for :func:`coordchart.schedule.pipeline.solve`.

    Returns
    -------
    dict
        The :data:`RESULT_COLUMNS` but ``case``: durations in s, ``None`` where a case has no value.
    """
    from ..pipeline.solve import solve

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
            from .figures import FIGURES, figure_outputs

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
