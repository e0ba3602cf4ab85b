"""The command line's outputs as one atomic commit, its exit statuses, and a light start-up."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from importlib.metadata import version

import coordchart.schedule.pipeline.solve  # noqa: F401 - the module whose solve() is patched
import pytest
from coordchart.chart import bundled_scenario_path
from coordchart.schedule.cli import main as cli
from coordchart.schedule.cli.main import main


@pytest.mark.slow
def test_a_rerun_without_figures_removes_the_earlier_figures(tmp_path):
    scenario = str(bundled_scenario_path("transit_b"))
    assert main(["solve", scenario, "--out", str(tmp_path)]) == 0
    assert (tmp_path / "chart.png").exists() and (tmp_path / "joints.png").exists()
    assert main(["solve", scenario, "--out", str(tmp_path), "--no-figures"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.json", "trajectory.csv"]


@pytest.mark.slow
def test_a_figure_that_cannot_be_written_leaves_the_earlier_outputs_untouched(tmp_path, capsys):
    scenario = str(bundled_scenario_path("transit_b"))
    assert main(["solve", scenario, "--out", str(tmp_path), "--no-figures"]) == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    (tmp_path / "joints.png").mkdir()  # a figure cannot replace a folder: refused before planning
    assert main(["solve", scenario, "--out", str(tmp_path), "--dt", "0.004"]) == 2
    assert "cannot write the outputs" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_a_bug_is_exit_1_with_one_sentence_not_an_invalid_scenario(tmp_path, capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise ValueError("an internal inconsistency")

    monkeypatch.setattr(sys.modules["coordchart.schedule.pipeline.solve"], "solve", broken)
    assert main(["solve", str(bundled_scenario_path("transit_b")), "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error" in err and "invalid scenario" not in err
    assert not list(tmp_path.iterdir())


def test_ctrl_c_is_exit_130_and_writes_nothing(tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sys.modules["coordchart.schedule.pipeline.solve"], "solve", interrupted)
    assert main(["solve", str(bundled_scenario_path("transit_b")), "--out", str(tmp_path)]) == cli.EXIT_INTERRUPTED
    assert "interrupted" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_no_coordination_says_how_to_see_why(tmp_path, capsys):
    scenario = str(bundled_scenario_path("deadlock"))
    assert main(["solve", scenario, "--out", str(tmp_path)]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"coordchart chart {scenario}" in err


@pytest.mark.slow
def test_summary_names_the_tool_and_its_layout(tmp_path):
    assert main(["solve", str(bundled_scenario_path("transit_b")), "--out", str(tmp_path), "--no-figures"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["schema_version"] == 3 and summary["coordchart_version"] == version("coordchart")
    assert summary["method"] == summary["provenance"][-1]["step"] == "min_delay_robot1_first"
    assert summary["scenario_path"] == str(bundled_scenario_path("transit_b").resolve())


@pytest.mark.slow
@pytest.mark.parametrize(
    "args",
    [["check"], ["--help"], ["solve", "--no-figures", "--out", "{out}"]],
    ids=["check", "help", "solve-no-figures"],
)
def test_start_up_loads_no_heavy_module(args, tmp_path):
    """Start-up: `check`, `--help` and a solve without figures or NLP import neither scipy, CasADi, toppra nor
    matplotlib (transit_b needs no NLP; scipy is for handshakes only)."""
    argv = [a.format(out=tmp_path) for a in args] + [str(bundled_scenario_path("transit_b"))]
    code = (
        "import sys; from coordchart.schedule.cli.main import main\n"
        f"try:\n    main({argv!r})\n"
        "except SystemExit:\n    pass\n"
        "print(sorted(m for m in ('scipy', 'casadi', 'toppra', 'matplotlib', 'rosbags') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "[]"


@pytest.mark.slow
def test_importing_and_animating_leave_logging_and_the_backend_alone(tmp_path):
    """Global state is the application's: no logger level set on import, no backend switched by animate()."""
    code = (
        "import logging, matplotlib, sys\n"
        "matplotlib.use('svg')\n"
        "import coordchart.schedule.report.animation, coordchart.schedule.cli.main\n"
        "import coordchart.schedule.execution.replay\n"
        "import coordchart.schedule.planning.nlp.common, coordchart.schedule.study.runner\n"
        "from coordchart import chart, schedule\nfrom coordchart.schedule.report import animation\n"
        "levels = [n for n in logging.root.manager.loggerDict if logging.getLogger(n).level]\n"
        "result = schedule.solve(chart.load_scenario(chart.bundled_scenario_path('transit_b')))\n"
        f"animation.animate(result, {str(tmp_path / 'a.gif')!r}, frames=2)\n"
        "print(levels, matplotlib.get_backend())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "[] svg"


def test_solve_announces_each_stage_once_as_it_begins():
    from coordchart.schedule import solve
    from support.cells import scenario

    seen: list[str] = []
    solve(scenario("transit_b"), progress=seen.append)
    assert seen[0] == "chart" and "time laws" in seen and "verification" in seen
    assert all(a != b for a, b in itertools.pairwise(seen))  # a stage is told again only after another


def test_the_executable_ends_with_the_commands_status_and_every_line_it_printed(tmp_path):
    """``python -m coordchart`` (as the ``coordchart`` script) ends the process as soon as the command returns:
    what the command printed to a pipe is all there, and its exit status is the command's."""
    run = [sys.executable, "-m", "coordchart"]
    valid = subprocess.run([*run, "check", str(bundled_scenario_path("transit_b"))], capture_output=True, text=True)
    assert (valid.returncode, valid.stdout) == (0, "ok: transit_b is a valid scenario\n")
    missing = subprocess.run([*run, "check", str(tmp_path / "none.toml")], capture_output=True, text=True)
    assert missing.returncode == 2 and "none.toml" in missing.stderr
    solved = subprocess.run(
        [*run, "solve", str(bundled_scenario_path("transit_b")), "--out", str(tmp_path / "out"), "--no-figures"],
        capture_output=True,
        text=True,
    )
    assert solved.returncode == 0 and solved.stdout.startswith("transit_b: ")
    assert solved.stdout.splitlines()[-1].startswith("wrote ") and (tmp_path / "out" / "summary.json").is_file()


@pytest.mark.parametrize(("name", "quick"), [("check", True), ("solve", True), ("study", False)])
def test_only_a_study_ends_its_process_the_usual_way(monkeypatch, name, quick):
    import coordchart.schedule.cli as executable

    ended = []
    monkeypatch.setattr(sys, "argv", ["coordchart", name])
    monkeypatch.setattr(cli, "main", lambda: 3)
    monkeypatch.setattr(executable.os, "_exit", lambda status: ended.append(("at once", status)))

    def usual(status):
        ended.append(("usual", status))
        raise SystemExit(status)

    monkeypatch.setattr(sys, "exit", usual)
    try:
        executable.command()
    except SystemExit as exit_:
        assert exit_.code == 3 and not quick
    assert ended == [("at once" if quick else "usual", 3)]
