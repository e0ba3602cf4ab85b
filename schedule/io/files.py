"""Writing outputs atomically: every file goes to a temporary name first, then is renamed into place.

A failed run leaves no partial file, and an earlier run's file survives until
the new one is complete.
"""

from __future__ import annotations

import errno
import io
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Literal

import numpy as np

from ...errors import OutputError

if TYPE_CHECKING:
    from ..model.trajectory import Trajectory

CSV_COLUMNS = (
    "t,s1,s2,robot1_q1,robot1_q2,robot2_q1,robot2_q2,robot1_qd1,robot1_qd2,robot2_qd1,robot2_qd2,"
    "robot1_qdd1,robot1_qdd2,robot2_qdd1,robot2_qdd2"
)


def csv_columns(arms: int) -> str:
    """The ``trajectory.csv`` header of a cell of ``arms`` arms (:data:`CSV_COLUMNS` for two)."""
    robots = [f"robot{k}" for k in range(1, arms + 1)]
    names = ["t", *(f"s{k}" for k in range(1, arms + 1))]
    for quantity in ("q", "qd", "qdd"):
        names += [f"{robot}_{quantity}{joint}" for robot in robots for joint in (1, 2)]
    return ",".join(names)


#: A writer fills one output file through its (binary) handle.
Writer = Callable[[IO[bytes]], None]


@dataclass(frozen=True)
class FolderWriter:
    """Fills one output folder: ``write(path)`` creates the folder ``path`` (absent until then) and its files.

    The folder is built under a temporary parent, so the name ``path.name`` it sees is its final one
    (rosbags names a bag's storage file after its folder).
    """

    write: Callable[[Path], None]


#: What :func:`commit_all` writes: a file through a :data:`Writer`, or a folder through a :class:`FolderWriter`.
Output = tuple[Path, Writer | FolderWriter]


def commit_all(files: Iterable[Output], stale: Iterable[Path] = ()) -> list[Path]:
    """Write several files and folders to unique temporaries, and rename them into place only once all succeeded.

    Parameters
    ----------
    files : iterable of (Path, Writer or FolderWriter)
    stale : iterable of Path
        Earlier output files this run replaces by nothing (a figure not drawn this time): removed
        after the renames, so a folder never mixes two runs.

    Returns
    -------
    list of Path
        The files and folders written.
    """
    files = list(files)
    check_targets((path, isinstance(write, FolderWriter)) for path, write in files)
    staged: list[tuple[str, Path]] = []
    roots: list[str] = []  # every temporary file and folder made, removed whatever happens
    try:
        for path, write in files:
            path.parent.mkdir(parents=True, exist_ok=True)
            root, temporary = _reserve(path, isinstance(write, FolderWriter))
            roots.append(root)
            _fill(temporary, write)
            staged.append((temporary, path))
        _replace_all(staged)
        written = {path for _, path in staged}
        for path in stale:
            if path not in written and path.is_file():
                path.unlink()
    finally:
        for root in roots:
            _remove(root)
    return [path for _, path in staged]


def check_targets(targets: Iterable[tuple[Path, bool]]) -> None:
    """Refuse outputs that cannot be written, before anything is: one sentence naming the path.

    Parameters
    ----------
    targets : iterable of (Path, bool)
        Each output's path and whether it is a folder.

    Raises
    ------
    OutputError
        A file target is an existing folder or a folder target an existing file, one target lies
        inside another file target, a parent on the way is a file, or the nearest existing folder is
        not writable.
    """
    targets = [(Path(os.path.abspath(path)), folder) for path, folder in targets]
    files = {path for path, folder in targets if not folder}
    for path, folder in targets:
        inside = next((parent for parent in path.parents if parent in files), None)
        if inside is not None:
            raise OutputError(f"{path} would lie inside {inside}, which is written as a file")
        if path.is_dir() and not folder:
            raise OutputError(f"{path} is a folder, where a file is to be written")
        if path.exists() and not path.is_dir() and folder:
            raise OutputError(f"{path} is a file, where a folder is to be written")
        existing = next(parent for parent in path.parents if parent.exists())
        if not existing.is_dir():
            raise OutputError(f"{existing} is a file, so {path} cannot be written")
        if not os.access(existing, os.W_OK | os.X_OK):
            raise OutputError(f"{existing} is not writable, so {path} cannot be written")


def _reserve(path: Path, folder: bool) -> tuple[str, str]:
    """A unique temporary name beside ``path``: ``(what to remove at the end, where to write)``.

    A folder is staged as ``.NAME.XXXX.tmp/NAME``, inside the target's own parent, so that the
    final rename stays on one file system even when that parent is a mount point.
    """
    if folder:
        root = tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        return root, os.path.join(root, path.name)
    fd, root = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    return root, root


def _fill(temporary: str, write: Writer | FolderWriter) -> None:
    """Write one output at its temporary name (a folder's writer creates it; mkstemp made a file private)."""
    if isinstance(write, FolderWriter):
        write.write(Path(temporary))
        return
    with open(temporary, "wb") as handle:
        write(handle)
    os.chmod(temporary, 0o666 & ~_umask())


def _replace_all(staged: list[tuple[str, Path]]) -> None:
    """Rename every temporary onto its target, or none: on a failure the earlier targets are restored.

    A file never replaces a folder, nor a folder a file (neither is an earlier output). An earlier
    folder is moved aside whole before its new one takes its name, so no folder mixes two runs.
    """
    replaced: list[tuple[Path, str | None]] = []
    try:
        for temporary, path in staged:
            backup = None
            _check_kind(Path(temporary).is_dir(), path)
            if path.exists():
                backup = _aside(path, ".old")
            replaced.append((path, backup))
            os.replace(temporary, path)
    except BaseException:
        for path, backup in reversed(replaced):
            if path.exists() or path.is_symlink():
                _remove(_aside(path, ".new"))
            if backup is not None:
                os.replace(backup, path)
        raise
    finally:
        for _, backup in replaced:
            if backup is not None:
                _remove(backup)


def _check_kind(folder: bool, path: Path) -> None:
    """Refuse to replace a folder by a file or a file by a folder."""
    if path.is_dir() and not folder:
        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(path))
    if path.exists() and not path.is_dir() and folder:
        raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(path))


def _aside(path: Path, suffix: str) -> str:
    """Move ``path`` (a file or a folder) to a fresh hidden name beside it; returns that name."""
    if path.is_dir():
        # rename(2) may replace an empty folder: the fresh one reserves the name.
        aside = tempfile.mkdtemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    else:
        fd, aside = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
        os.close(fd)
    os.replace(path, aside)
    return aside


def _remove(path: str) -> None:
    """Remove a temporary file or folder (its whole tree) if it is still there."""
    if os.path.isdir(path) and not os.path.islink(path):
        shutil.rmtree(path)
    elif os.path.lexists(path):
        os.unlink(path)


def text_writer(write_text: Callable[[IO[str]], None]) -> Writer:
    """A :data:`Writer` from a function that writes UTF-8 text (newlines as ``\\n``)."""

    def write(handle: IO[bytes]) -> None:
        text = io.TextIOWrapper(handle, encoding="utf-8", newline="\n")
        write_text(text)
        text.flush()
        text.detach()  # the caller closes the file

    return write


def _umask() -> int:
    """The process umask (mkstemp creates files private; outputs get the usual permissions)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def trajectory_writer(trajectory: Trajectory) -> Writer:
    """A writer of ``trajectory.csv``: the contract's columns, every number lossless.

    Times are written as the shortest decimal that reads back as the same double (the last
    one as summary.json's ``duration``), the other columns with 17 significant digits.
    """
    # Adding 0.0 turns -0.0 into 0.0, so a controller reading "at rest" sees plain zeros.
    table = np.column_stack([trajectory.s, trajectory.q, trajectory.qd, trajectory.qdd]) + 0.0
    row_format = ",".join(["%.17g"] * table.shape[1])
    header = csv_columns(trajectory.s.shape[1])

    def write(handle: IO[str]) -> None:
        handle.write(header + "\n")
        handle.writelines(
            f"{t!r},{row_format % tuple(row)}\n" for t, row in zip(trajectory.t.tolist(), table.tolist(), strict=True)
        )

    return text_writer(write)


#: Resolution of the written figures, dots per inch.
FIGURE_DPI = 110
#: Pillow's PNG options: the least zlib effort. PNG is lossless at every level; level 1 encodes in about half the
#: default's time (some 85 ms less for the two default figures of a solve), the files 10-25 % larger.
PNG_ENCODING: dict[str, int] = {"compress_level": 1}


def json_writer(document: Any) -> Writer:
    """A writer of a JSON document (NaN written as null)."""

    def write(handle: IO[str]) -> None:
        json.dump(_finite(document), handle, indent=2)
        handle.write("\n")

    return text_writer(write)


@dataclass(frozen=True)
class FigureLayout:
    """How a figure is laid out: :func:`new_figure`'s arguments.

    Attributes
    ----------
    shape : (int, int)
        Rows and columns of Axes.
    size : (float, float)
        Width and height, inches.
    margins : tuple of (str, float)
        ``Figure.subplots_adjust``'s keywords (shares of the figure), which fix the layout so that the figure
        is drawn once; empty: the layout is measured (constrained).
    share_x : bool
        The plots of a column share their x axis (tick labels on the bottom row only).
    """

    shape: tuple[int, int] = (1, 1)
    size: tuple[float, float] = (6.5, 6.0)
    margins: tuple[tuple[str, float], ...] = ()
    share_x: bool = False

    def __post_init__(self) -> None:
        # Tuples whatever the caller passed (lists, a dict's items), so that a layout is a key of the prepared figures.
        object.__setattr__(self, "shape", tuple(self.shape))
        object.__setattr__(self, "size", tuple(self.size))
        object.__setattr__(self, "margins", tuple(tuple(pair) for pair in self.margins))


#: One plot of 6.5 x 6 inches, its layout measured.
DEFAULT_LAYOUT = FigureLayout()


#: Major ticks :func:`readied_ticks` makes on each axis: more than any plot of the command's figures draws.
TICKS_AHEAD = 10
#: Figures made ahead of their drawing (:func:`prepare_figures`), each with its Axes, by layout.
_PREPARED: dict[FigureLayout, tuple[Any, Any]] = {}


def prepare_figures(layouts: Iterable[FigureLayout]) -> None:
    """Make a figure of each layout now, for the next :func:`new_figure` of it outside pyplot.

    A process that draws later (the figure worker, waiting for a result) makes its figures while it waits, and
    the drawing it is asked for then starts from them.
    """
    for layout in layouts:
        _PREPARED[layout] = _made_figure(layout, pyplot=False)


def readied_ticks(count: int = TICKS_AHEAD) -> Iterator[None]:
    """Make ``count`` major ticks on each axis of the prepared figures, yielding after each axis.

    Drawing makes a plot's ticks as it needs them, each a few artists with
    their properties copied from the axis's first, and they cost about as
    much as drawing them: a drawing that needs no more than are made here
    makes none. A caller with something else to do stops between axes.
    """
    for _, axes in list(_PREPARED.values()):
        for ax in np.ravel(axes):
            for axis in (ax.xaxis, ax.yaxis):
                axis.get_major_ticks(count)
                yield


def drop_prepared_figures() -> None:
    """Forget the figures :func:`prepare_figures` made that no drawing took."""
    _PREPARED.clear()


def new_figure(layout: FigureLayout = DEFAULT_LAYOUT, pyplot: bool = False) -> tuple[Any, Any]:
    """A figure of ``layout`` and its Axes (one, or an array for its shape).

    Outside pyplot's global state (no backend, no figure manager) unless ``pyplot``: a figure a notebook shows.
    """
    prepared = None if pyplot else _PREPARED.pop(layout, None)
    return prepared if prepared is not None else _made_figure(layout, pyplot)


def _made_figure(layout: FigureLayout, pyplot: bool) -> tuple[Any, Any]:
    """A new figure of ``layout`` and its Axes (:func:`new_figure`)."""
    engine: Literal["constrained"] | None = None if layout.margins else "constrained"
    if pyplot:
        import matplotlib.pyplot as plt

        figure = plt.figure(figsize=layout.size, layout=engine)
    else:
        from matplotlib.figure import Figure

        figure = Figure(figsize=layout.size, layout=engine)
    if layout.margins:
        figure.subplots_adjust(**dict(layout.margins))
    return figure, figure.subplots(*layout.shape, sharex="col" if layout.share_x else False)


def figure_writer(draw: Callable[[Any], Any], layout: FigureLayout = DEFAULT_LAYOUT) -> Writer:
    """A :data:`Writer` of a PNG: ``draw`` fills the Axes of a :func:`new_figure` of ``layout``.

    With margins the figure is drawn once. Without them the layout is measured (constrained,
    then a tight bounding box), which draws it twice and takes most of a second for a grid of plots.
    """

    def write(handle: IO[bytes]) -> None:
        figure, axes = new_figure(layout)
        draw(axes)
        if layout.margins:
            figure.savefig(handle, format="png", dpi=FIGURE_DPI, pil_kwargs=PNG_ENCODING)
        else:
            # A tight bounding box keeps a legend placed beside its Axes inside the picture.
            figure.savefig(
                handle, format="png", dpi=FIGURE_DPI, bbox_inches="tight", pad_inches=0.1, pil_kwargs=PNG_ENCODING
            )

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
    from ..model.trajectory import Trajectory  # the command line checks output places before it loads the model

    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return Trajectory(table[:, 0], table[:, 1:3], table[:, 3:7], table[:, 7:11], table[:, 11:15])
