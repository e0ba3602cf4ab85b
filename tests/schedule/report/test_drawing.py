"""The figure worker draws a result's figures byte for byte as the command itself would, and never loses one."""

from __future__ import annotations

import io
import os
import pickle
import sys
from pathlib import Path

import pytest
from coordchart.schedule.report import drawing
from coordchart.schedule.report.drawing import FigureWorker, draw_all

from ...support.cells import planned_cell, solved


def _drawn_here(result, smooth=False) -> dict[str, bytes]:
    pictures = {}
    for path, write in result.figures(".", smooth):
        buffer = io.BytesIO()
        write(buffer)
        pictures[path.name] = buffer.getvalue()
    return pictures


def _written(outputs) -> dict[str, bytes]:
    pictures = {}
    for path, write in outputs:
        buffer = io.BytesIO()
        write(buffer)
        pictures[path.name] = buffer.getvalue()
    return pictures


@pytest.mark.slow
def test_the_workers_figures_are_the_bytes_drawn_here(tmp_path, monkeypatch):
    """Started from a folder whose own pickle.py would shadow the standard library's, were it on the path."""
    result = solved("transit_b")
    (tmp_path / "pickle.py").write_text("raise SystemExit(3)\n")
    monkeypatch.chdir(tmp_path)
    worker = FigureWorker.start()
    assert worker is not None
    with worker:
        pictures = _written(worker.figures(result, "out"))
    assert worker.process.returncode == 0  # it answered and ended by itself
    assert sorted(worker._answer) == ["chart.png", "joints.png"]  # the writers took its answer, not the fallback
    assert pictures == _drawn_here(result)
    assert sorted(pictures) == ["chart.png", "joints.png"]


def test_without_a_worker_the_figures_are_drawn_here(tmp_path):
    assert FigureWorker.start(python=str(tmp_path / "no-such-python")) is None


@pytest.mark.slow
def test_a_worker_that_ends_without_an_answer_leaves_the_figures_to_this_process():
    result = solved("transit_b")
    worker = FigureWorker.start(python="/bin/true")  # exits at once, answering nothing
    assert worker is not None
    with worker:
        pictures = _written(worker.figures(result, "out"))
    assert worker._answer is None
    assert pictures == _drawn_here(result)


def test_what_the_worker_prints_stays_off_its_answer(monkeypatch, capsys):
    monkeypatch.setattr(sys, "stdout", sys.stdout)  # _serve points it at stderr; restored after the test
    monkeypatch.setattr(drawing, "_warm_up", lambda: print("Matplotlib is building the font cache"))
    monkeypatch.setattr(drawing, "draw_all", lambda result, smooth: {"chart.png": b"png"})
    sink = io.BytesIO()
    drawing._serve(io.BytesIO(pickle.dumps((None, False))), sink)
    assert pickle.loads(sink.getvalue()) == {"chart.png": b"png"}
    assert "font cache" in capsys.readouterr().err


def test_the_worker_makes_ticks_until_its_request_comes(monkeypatch):
    """An axis's ticks at a time, asking between them: a request already waiting stops it after the first."""
    made = []

    def ticks():
        for axis in range(6):
            made.append(axis)
            yield

    monkeypatch.setattr(sys, "stdout", sys.stdout)
    monkeypatch.setattr(drawing, "_warm_up", lambda: None)
    monkeypatch.setattr(drawing, "draw_all", lambda result, smooth: {})
    monkeypatch.setattr("coordchart.schedule.io.files.readied_ticks", ticks)
    read, write = os.pipe()
    with os.fdopen(read, "rb") as source:
        assert not drawing._asked(source)  # nothing sent yet
        with os.fdopen(write, "wb") as request:
            request.write(pickle.dumps((None, False)))
        assert drawing._asked(source)
        drawing._serve(source, io.BytesIO())
    assert made == [0]
    drawing._serve(io.BytesIO(pickle.dumps((None, False))), io.BytesIO())  # no pipe: it cannot tell, so serves
    assert made == [0, 0]


def test_the_worker_runs_without_docstrings_only_where_that_bytecode_is_there(monkeypatch, tmp_path):
    """``-OO`` only where the standard library's, matplotlib's and the worker's own bytecode at that level exists;
    else every worker would compile its imports from source."""
    written = set()

    def cached(source, optimization):
        assert optimization == 2
        return str(tmp_path / (Path(source).name + ".opt-2.pyc"))

    monkeypatch.setattr(drawing.importlib.util, "cache_from_source", cached)
    for name in ("inspect.py", "figure.py", "drawing.py"):
        assert not drawing.optimized_bytecode_ready(), written
        (tmp_path / f"{name}.opt-2.pyc").write_bytes(b"")
        written.add(name)
    assert drawing.optimized_bytecode_ready()
    with pytest.raises(RuntimeError, match="-OO"):
        drawing.write_optimized_bytecode()  # this interpreter keeps its docstrings


def test_junk_on_the_workers_stdout_is_no_answer():
    assert drawing._pictures_in(3) is None
    assert drawing._pictures_in({"chart.png": "not bytes"}) is None
    assert drawing._pictures_in({"chart.png": b"png", "joints.png": ValueError("x")}) is not None


def test_a_figure_that_fails_in_a_forked_copy_comes_back_as_its_error(monkeypatch):
    class Result:
        """Three figures: the first and third drawn in the forked copy, the second here; each says where."""

        def figures(self, folder, smooth):
            def good(handle):
                handle.write(str(os.getpid()).encode())

            def bad(handle):
                raise ValueError("no jerk-limited schedule to draw")

            return [(drawing.Path(name), write) for name, write in (("a", bad), ("b", good), ("c", good))]

    monkeypatch.setattr(drawing, "available_cores", lambda: 2)
    pictures = draw_all(Result(), smooth=False)
    assert isinstance(pictures["a"], ValueError) and "jerk-limited" in str(pictures["a"])
    assert pictures["b"] == str(os.getpid()).encode() != pictures["c"]


def test_an_error_the_worker_sends_back_is_raised_by_the_writer():
    worker = FigureWorker(process=None)  # type: ignore[arg-type]
    worker._answer = {"joints.png": ValueError("no jerk-limited schedule to draw")}
    worker._exchange = _finished_thread()

    def fallback(handle):
        raise AssertionError("the worker answered: nothing is drawn here")

    with pytest.raises(ValueError, match="jerk-limited"):
        worker._writer("joints.png", fallback)(io.BytesIO())


def _finished_thread():
    import threading

    thread = threading.Thread(target=lambda: None)
    thread.start()
    thread.join()
    return thread


@pytest.mark.slow
def test_the_command_draws_its_figures_through_the_worker(tmp_path, monkeypatch):
    from coordchart.chart import bundled_scenario_path
    from coordchart.schedule.cli.main import main

    started = []
    real_start = FigureWorker.start.__func__

    def start(cls, python=sys.executable):
        worker = real_start(cls, python)
        started.append(worker)
        return worker

    monkeypatch.setattr(FigureWorker, "start", classmethod(start))
    assert main(["solve", str(bundled_scenario_path("transit_b")), "--out", str(tmp_path), "--quiet"]) == 0
    assert len(started) == 1 and started[0].process.returncode == 0
    written = {name: (tmp_path / name).read_bytes() for name in ("chart.png", "joints.png")}
    assert written == _drawn_here(solved("transit_b"))


@pytest.mark.slow
def test_a_cells_charts_are_drawn_by_the_worker_as_here():
    plan = planned_cell("conveyor3")
    worker = FigureWorker.start()
    assert worker is not None
    with worker:
        pictures = _written(worker.figures(plan, "out"))
    assert sorted(worker._answer) == ["charts.png"]
    assert pictures == _drawn_here(plan)
    with pytest.raises(ValueError, match="no jerk-limited schedule"):
        plan.figures("out", smooth=True)
