"""Pictures of a study: a heat map of cycle time over a 2-D grid, a line plot over one parameter.

The drawing functions take and return a matplotlib ``Axes``; only
:func:`write_figures` makes figures, with the Agg backend, so importing this
module never touches pyplot.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..io.files import FigureLayout, Writer, commit_all, figure_writer

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from .store import StudyResult

#: Units of the varied keys by their last part; other keys are lengths.
UNITS = {"velocity_limit": "rad/s", "acceleration_limit": "rad/s²", "heading": "rad", "elbow": "", "seed": ""}
#: Markers of the cases without a duration.
#: Grids of at most this many cells get each cell's cycle time written in it.
ANNOTATED_CELLS = 100
MARKS = {"no_coordination": ("x", "black", "no coordination"), "invalid": ("o", "grey", "invalid scenario")}


@dataclass(frozen=True)
class Dimension:
    """A numeric direction of the study: a scalar key, or one component of a point key.

    Parameters
    ----------
    column : str
        The result column it is read from.
    component : int or None
        The component of a point value (0: x, 1: y), ``None`` for a number.
    label : str
        Axis label with its unit.
    """

    column: str
    component: int | None
    label: str

    def value(self, row: dict[str, Any]) -> float:
        """This dimension's value in a row."""
        value = row[self.column]
        return float(value if self.component is None else value[self.component])


def dimensions(result: StudyResult, length_unit: str = "length unit") -> tuple[list[Dimension], int]:
    """The numeric dimensions of a study, and how many varied directions are not numeric.

    A point key whose values differ in one component is one dimension; a full
    x-by-y grid of points is two.
    """
    numeric, other = [], 0
    for axis in result.study.axes:
        values = [row[axis.key] for row in result.rows]
        found = None if axis.random else _numeric(axis.key, values, length_unit)
        if found is None:
            other += len({repr(v) for v in values}) > 1
        else:
            numeric += found
    other += len(result.study.seeds) > 1
    return numeric, other


def _numeric(key: str, values: list[Any], length_unit: str) -> list[Dimension] | None:
    unit = UNITS.get(key.split(".")[-1], length_unit)
    label = f"{key} ({unit})" if unit else key
    if all(isinstance(v, (int, float)) for v in values):
        return [Dimension(key, None, label)] if len(set(values)) > 1 else []
    if not all(isinstance(v, list) and len(v) == 2 and all(isinstance(c, (int, float)) for c in v) for v in values):
        return None
    varying = [k for k in (0, 1) if len({v[k] for v in values}) > 1]
    distinct = len({tuple(v) for v in values})
    if len(varying) == 2 and distinct != len({v[0] for v in values}) * len({v[1] for v in values}):
        return None
    return [Dimension(key, k, f"{key} {'xy'[k]} ({unit})") for k in varying]


def draw_heatmap(result: StudyResult, x: Dimension, y: Dimension, ax: Axes) -> Axes:
    """Cycle time over a grid of two dimensions; cells without a duration are marked by status."""
    xs = sorted({x.value(r) for r in result.rows})
    ys = sorted({y.value(r) for r in result.rows})
    grid = np.full((len(ys), len(xs)), np.nan)
    for row in result.rows:
        if row["status"] == "ok":
            grid[ys.index(y.value(row)), xs.index(x.value(row))] = row["duration"]
    image = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(grid), cmap="viridis", shading="flat")
    ax.figure.colorbar(image, ax=ax, label="cycle time (s)")
    if grid.size <= ANNOTATED_CELLS:
        for (i, j), value in np.ndenumerate(grid):
            if np.isfinite(value):
                ax.text(
                    xs[j],
                    ys[i],
                    f"{value:.3f}",
                    ha="center",
                    va="center",
                    fontsize=7,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.6},
                )
    _mark_failures(result, lambda r: (x.value(r), y.value(r)), ax)
    ax.set_xlabel(x.label)
    ax.set_ylabel(y.label)
    ax.set_title(f"{result.study.scenario_path.stem}: cycle time over {len(result.rows)} cases (blank: no schedule)")
    return ax


def draw_line(result: StudyResult, x: Dimension, ax: Axes) -> Axes:
    """Cycle time, the chart lower bound, max(T1*, T2*) and the best baseline against one dimension."""
    rows = sorted((r for r in result.rows if r["status"] == "ok"), key=x.value)
    xs = [x.value(r) for r in rows]
    methods = {r["best_baseline_method"] for r in rows if r.get("best_baseline_method")}
    baseline = "best baseline" + (f" ({methods.pop()})" if len(methods) == 1 else "")
    # The best baseline often equals coordchart's duration: dashed with hollow markers on top of a thick solid
    # line, so both stay visible where they coincide.
    # The axis spans the schedule, the baseline and the chart bound: max(T1*, T2*) often lies far below them,
    # and an axis down to it would draw the three as one line.
    shown = [r[c] for r in rows for c in ("duration", "best_baseline", "chart_lower_bound") if r[c] is not None]
    low, high = (min(shown), max(shown)) if shown else (0.0, 1.0)
    pad = 0.08 * (high - low) or 0.01 * max(abs(high), 1.0)
    below = all(r["lower_bound"] is None or r["lower_bound"] < low - pad for r in rows)
    series = (
        ("duration", "coordchart", "o-", "tab:red", {"lw": 3.0, "ms": 5, "zorder": 2}),
        ("best_baseline", baseline, "s--", "tab:blue", {"lw": 1.2, "ms": 9, "mfc": "none", "mew": 1.5, "zorder": 3}),
        ("chart_lower_bound", "chart lower bound", "^:", "tab:green", {"ms": 5}),
        ("lower_bound", "max(T1*, T2*)" + (" (below the axis)" if below else ""), "v:", "tab:grey", {"ms": 4}),
    )
    for column, label, style, colour, look in series:
        ys = [np.nan if r[column] is None else r[column] for r in rows]
        ax.plot(xs, ys, style, color=colour, label=label, **look)
    ax.set_ylim(low - pad, high + pad)
    # Cases with no duration are marked along the bottom of the axis, at their x.
    _mark_failures(result, lambda r: (x.value(r), low - 0.5 * pad), ax)
    ax.set_xlabel(x.label)
    ax.set_ylabel("duration (s)")
    ax.set_title(f"{result.study.scenario_path.stem}: cycle time against {x.label.split(' (')[0]}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax


def _mark_failures(result: StudyResult, where, ax: Axes) -> None:
    for status, (marker, colour, label) in MARKS.items():
        points = [where(r) for r in result.rows if r["status"] == status]
        if points:
            px, py = zip(*points, strict=True)
            ax.scatter(px, py, marker=marker, color=colour, s=40, label=f"{label} ({len(points)})", zorder=3)
    if any(r["status"] in MARKS for r in result.rows):
        ax.legend(fontsize=8, loc="best", framealpha=0.9)


def _edges(centres: list[float]) -> np.ndarray:
    """Cell edges around sorted centres (half-way between neighbours), shape (n + 1,)."""
    c = np.asarray(centres, dtype=float)
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    middle = (c[1:] + c[:-1]) / 2
    return np.concatenate([[2 * c[0] - middle[0]], middle, [2 * c[-1] - middle[-1]]])


#: The figures a study may draw, and their layout (one plot of 7.5 x 5.5 inches, measured).
FIGURES = ("heatmap.png", "line.png")
LAYOUT = FigureLayout(size=(7.5, 5.5))


def write_figures(result: StudyResult, out: Path, length_unit: str = "length unit") -> list[Path]:
    """Write ``heatmap.png`` (two numeric dimensions) or ``line.png`` (one) atomically; see :func:`figure_outputs`."""
    return commit_all(figure_outputs(result, out, length_unit))


def figure_outputs(result: StudyResult, out: Path, length_unit: str = "length unit") -> list[tuple[Path, Writer]]:
    """``heatmap.png`` (two numeric dimensions) or ``line.png`` (one), if the study has that shape, as writers.

    A study with other varied directions (more keys, seeds, lists of
    non-numeric values) gets no figure: a picture would hide them.
    """
    numeric, other = dimensions(result, length_unit)
    if other or not 1 <= len(numeric) <= 2 or not any(r["status"] == "ok" for r in result.rows):
        return []
    if len(numeric) == 2:
        draw = lambda ax: draw_heatmap(result, numeric[0], numeric[1], ax)  # noqa: E731
        return [(out / "heatmap.png", figure_writer(draw, LAYOUT))]
    return [(out / "line.png", figure_writer(lambda ax: draw_line(result, numeric[0], ax), LAYOUT))]
