"""A second process that draws a result's figures, started before the solve so that its imports overlap it.

Importing matplotlib and drawing the first figure cost about as much CPU as a
solve, and neither needs the solve: a :class:`FigureWorker` is a fresh
interpreter (``python -m coordchart.schedule.report.drawing``) that imports
matplotlib and the report and draws a small figure while the solve runs on
the other core. Sent the result, it draws every figure while this process
writes the CSV and JSON, and sends back the PNG bytes.

The worker's figures are the result's own (``figures(folder, smooth)`` of a
:class:`~.result.Result` or a :class:`~.cell.CellPlan`), drawn by the same
code: the same bytes. Where no worker starts, or one ends without an answer,
the figures are drawn here instead; an error drawing a figure is raised here
as it was raised there.
"""

from __future__ import annotations

import importlib.util
import io
import os
import pickle
import select
import subprocess
import sys
import threading
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import IO, TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from ..io.files import Writer


class Drawable(Protocol):
    """What has figures to draw: a :class:`~.result.Result` (chart and joints) or a
    :class:`~.cell.CellPlan` (its pairs' charts)."""

    def figures(self, folder: str | Path, smooth: bool = False) -> list[tuple[Path, Writer]]:
        """The figures in ``folder``, each a file and its writer."""
        ...


#: How long a written figure waits for the worker's answer before it is drawn here instead, s.
WORKER_PATIENCE = 120.0
#: The worker does no linear algebra worth a thread pool, and draws headless whatever the caller's backend.
WORKER_ENVIRONMENT = {"MPLBACKEND": "Agg", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}

#: What the worker answers: each figure's file name and its PNG bytes, or the exception drawing it raised.
Pictures = dict[str, bytes | BaseException]


@dataclass
class FigureWorker:
    """A drawing process; ``with FigureWorker.start() as worker`` ends it however the block ends.

    Attributes
    ----------
    process : subprocess.Popen
        The worker: it reads one pickled request on stdin and writes its pickled :data:`Pictures` on stdout.
    """

    process: subprocess.Popen[bytes]
    _answer: Pictures | None = None
    _exchange: threading.Thread | None = None

    @classmethod
    def start(cls, python: str = sys.executable) -> FigureWorker | None:
        """A worker warming up in a new ``python``, or ``None`` if none can be started here or this process has
        a single core (the worker would only take turns with the solve)."""
        if available_cores() < 2:
            return None
        # -P: the working folder is not on the worker's path, so no file there can shadow a module it imports.
        command = [python, "-P", *(["-OO"] if optimized_bytecode_ready() else []), "-m", __name__]
        environment = {**os.environ, **WORKER_ENVIRONMENT}
        try:
            process = subprocess.Popen(
                command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, env=environment
            )
        except OSError:
            return None
        return cls(process)

    def __enter__(self) -> FigureWorker:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def figures(self, result: Drawable, folder: str | Path, smooth: bool = False) -> list[tuple[Path, Writer]]:
        """``result.figures(folder, smooth)``, drawn by the worker from now on: each writer waits for its PNG.

        Call it before writing the other outputs, so that the figures are drawn meanwhile.
        """
        drawn_here = result.figures(folder, smooth)
        try:
            request = pickle.dumps((result, smooth), protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:  # a result that cannot be sent is drawn here
            self.close()
            return drawn_here
        self._exchange = threading.Thread(target=self._ask, args=(request,), daemon=True)
        self._exchange.start()
        return [(path, self._writer(path.name, fallback)) for path, fallback in drawn_here]

    def close(self) -> None:
        """End the worker if it is still running (a solve that failed never sends it a result)."""
        if self.process.poll() is None:
            self.process.kill()
        if self._exchange is not None:
            # It returns once the worker's stdout is closed: its forked copy does not hold it (draw_all).
            self._exchange.join(WORKER_PATIENCE)
        self.process.wait()
        for stream in (self.process.stdin, self.process.stdout):
            if stream is not None:
                stream.close()

    def _ask(self, request: bytes) -> None:
        """Send the request and keep the answer (``None`` if the worker ends without one)."""
        try:
            answer, _ = self.process.communicate(request)
            if self.process.returncode == 0:
                self._answer = _pictures_in(pickle.loads(answer))
        except Exception:  # a broken pipe, or an answer that is no pickle: the figures are drawn here
            self._answer = None

    def _pictures(self) -> Pictures | None:
        """The worker's answer, waited for; ``None`` if it has none (or is past :data:`WORKER_PATIENCE`)."""
        if self._exchange is None:
            return None
        self._exchange.join(WORKER_PATIENCE)
        if self._exchange.is_alive():
            self.close()
        return self._answer

    def _writer(self, name: str, fallback: Writer) -> Writer:
        """A writer of the worker's picture ``name``, or of ``fallback`` where the worker has none."""

        def write(handle: IO[bytes]) -> None:
            pictures = self._pictures()
            if pictures is None or name not in pictures:
                fallback(handle)
                return
            picture = pictures[name]
            if isinstance(picture, BaseException):
                raise picture
            handle.write(picture)

        return write


def figures_of(
    drawable: Drawable, folder: str | Path, worker: FigureWorker | None, smooth: bool = False
) -> list[tuple[Path, Writer]]:
    """``drawable``'s figures in ``folder``, drawn by ``worker`` from now on where there is one."""
    return worker.figures(drawable, folder, smooth) if worker else drawable.figures(folder, smooth)


def available_cores() -> int:
    """The cores this process may run on (its affinity where the system tells it, else the machine's)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def optimized_bytecode_ready() -> bool:
    """Whether the worker's imports have bytecode without docstrings (``-OO``): the standard library's, matplotlib's
    and this module's, which :func:`write_optimized_bytecode` writes at install.

    Without docstrings matplotlib does not fill in its artists' property lists at import, about a tenth of a
    second; where that bytecode is missing (and is not written, or cannot be), a worker run with ``-OO`` would
    compile its imports from source every time instead, so it runs without.
    """
    matplotlib = importlib.util.find_spec("matplotlib")
    if matplotlib is None or matplotlib.origin is None:
        return False
    sources = (
        Path(os.__file__).with_name("inspect.py"),
        Path(matplotlib.origin).with_name("figure.py"),
        Path(__file__),
    )
    return all(Path(importlib.util.cache_from_source(str(source), optimization=2)).is_file() for source in sources)


def write_optimized_bytecode() -> None:
    """Import and warm up what the worker does, and import what unpickling any result may, in an interpreter
    run with ``-OO`` that writes bytecode: the bytecode :func:`optimized_bytecode_ready` looks for, where it is
    missing (``make`` runs it at install).

    Raises
    ------
    RuntimeError
        The interpreter is not run with ``-OO``, or writes no bytecode.
    """
    if sys.flags.optimize < 2 or sys.dont_write_bytecode:
        raise RuntimeError("run it in python -OO, with PYTHONDONTWRITEBYTECODE unset")
    _warm_up()
    # And what drawing and unpickling a result may import: an NLP's solution or a jerk-limited plan brings CasADi.
    from ..io import forked  # noqa: F401
    from ..planning.jerk import plan  # noqa: F401
    from ..planning.nlp import path_rate, time_domain  # noqa: F401


def _pictures_in(answer: object) -> Pictures | None:
    """``answer`` if it is :data:`Pictures` (file names to bytes or exceptions), else ``None``."""
    if isinstance(answer, dict) and all(
        isinstance(name, str) and isinstance(picture, bytes | BaseException) for name, picture in answer.items()
    ):
        return answer
    return None


def draw_all(result: Drawable, smooth: bool) -> Pictures:
    """Every figure of ``result`` as PNG bytes by file name, or the exception drawing it raised.

    With a second core, every other figure is drawn in a forked copy of this process meanwhile
    (:class:`~coordchart.schedule.io.forked.Forked`); those the copy ends without are drawn here.
    """
    from ...errors import PlanningError
    from ..io.forked import Forked

    figures = result.figures(".", smooth)
    forked, here = figures[0::2], figures[1::2]
    copy = Forked.start(partial(_drawn, forked), "figures") if here and available_cores() >= 2 else None
    if copy is None:
        return _drawn(figures)
    pictures = _drawn(here)
    try:
        pictures.update(copy.result())
    except PlanningError:
        pictures.update(_drawn(forked))
    return pictures


def _drawn(figures: list[tuple[Path, Writer]]) -> Pictures:
    """Each figure's PNG bytes by file name, or the exception drawing it raised."""
    pictures: Pictures = {}
    for path, write in figures:
        buffer = io.BytesIO()
        try:
            write(buffer)
        except Exception as error:  # sent back and raised by the command, as drawing there would raise it
            pictures[path.name] = error
        else:
            pictures[path.name] = buffer.getvalue()
    return pictures


def _warm_up() -> None:
    """Import what unpickling a result and drawing need, draw a small figure (fonts, tick and text caches), and
    make the figures of a result's joints and chart (the joints first: theirs is the longer drawing, so their
    ticks are made first, :func:`_serve`)."""
    from ..io.files import FigureLayout, new_figure, prepare_figures
    from .result import CHART_LAYOUT, JOINTS_LAYOUT  # and the classes a result holds (an NLP's come with it)

    small = FigureLayout(size=(2.0, 2.0), margins=(("left", 0.2), ("right", 0.9), ("bottom", 0.2), ("top", 0.8)))
    figure, ax = new_figure(small)
    ax.plot([0.0, 1.0], [0.0, 1.0], label="warm")
    ax.set_title("warm")
    ax.legend()
    figure.savefig(io.BytesIO(), format="png", dpi=30)
    prepare_figures([JOINTS_LAYOUT, CHART_LAYOUT])


def _serve(source: IO[bytes], sink: IO[bytes]) -> None:
    """Warm up, read one request from ``source`` and write its pictures to ``sink``.

    Until the request comes, the prepared figures' ticks are made
    (:func:`~coordchart.schedule.io.files.readied_ticks`), an axis at a time:
    a request that comes first is served at once. ``sink`` is the worker's
    stdout: whatever Python code prints meanwhile goes to stderr instead.
    """
    from ..io.files import readied_ticks

    sys.stdout = sys.stderr
    _warm_up()
    for _ in readied_ticks():
        if _asked(source):
            break
    result, smooth = pickle.load(source)
    pickle.dump(draw_all(result, smooth), sink, protocol=pickle.HIGHEST_PROTOCOL)
    sink.flush()


def _asked(source: IO[bytes]) -> bool:
    """Whether a request is waiting on ``source``, or it cannot tell (a stream that is no pipe)."""
    try:
        return bool(select.select([source], [], [], 0.0)[0])
    except (OSError, ValueError):
        return True


if __name__ == "__main__":
    _serve(sys.stdin.buffer, sys.stdout.buffer)
    # The answer is out: the command waits for this process to end, not for matplotlib's clean-up.
    os._exit(0)
