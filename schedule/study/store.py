"""A study's storage: each finished case under ``DIR/cases/``, and the table in Parquet and CSV."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from ..io.files import Writer, commit_all, json_writer, text_writer
from .spec import FLOAT_COLUMNS, Case, Study, _is_number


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


def table_outputs(result: StudyResult, out: Path) -> list[tuple[Path, Writer]]:
    """The results table (Parquet and CSV), writers for :func:`~coordchart.schedule.io.files.commit_all`."""
    import pyarrow.parquet as pq

    table = to_arrow(result)
    return [
        (out / "results.parquet", lambda handle: pq.write_table(table, handle)),
        (out / "results.csv", _csv_writer(result)),
    ]


def to_arrow(result: StudyResult):
    """The rows as a ``pyarrow.Table``: a vector key (``robot2.base``) as a list of float64 per row, floats with
    nulls, ``seed`` as int64 (the CSV writes a vector as JSON text)."""
    import pyarrow as pa

    columns = {}
    for name in result.study.columns:
        raw = result.column(name)
        if raw and all(_is_vector(v) for v in raw):
            columns[name] = pa.array([[float(x) for x in v] for v in raw], type=pa.list_(pa.float64()))
            continue
        values = [cell_value(v) for v in raw]
        columns[name] = pa.array(values, type=_arrow_type(name, values))
    return pa.table(columns)


def _is_vector(value: Any) -> bool:
    """Whether a cell is a list of numbers (a varied vector key's value)."""
    return isinstance(value, (list, tuple)) and all(_is_number(x) for x in value)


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
