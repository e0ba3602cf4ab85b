"""Cell studies (issue 12): the study file, the table, executors, resuming after a kill, the figures."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from coordchart.chart import bundled_scenario_path
from coordchart.schedule.study.figures import dimensions, draw_line, write_figures
from coordchart.schedule.study.runner import run_study
from coordchart.schedule.study.spec import RESULT_COLUMNS, StudyError, load_study, parse_study
from coordchart.schedule.study.store import StudyResult, read_csv
from support.cells import ROOT

SWAP_A = bundled_scenario_path("swap_a")
#: 3 x 2 grid of robot 2's base on swap_a: two invalid (goal in collision), one deadlocked, three solved.
GRID = """
scenario = "swap_a.toml"
length_unit = "cm"
[vary]
"robot2.base" = { x = [62.0, 65.0, 68.0], y = [-3.0, 0.0] }
[solve]
nlp = "never"
"""
#: 3 x 2 grid of solvable cases, for the kill-and-resume test.
SOLVABLE = GRID.replace("[62.0, 65.0, 68.0]", "[68.0, 71.0, 74.0]")


def write_study(folder: Path, text: str) -> Path:
    """A study file next to a copy of swap_a.toml."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "swap_a.toml").write_text(SWAP_A.read_text())
    path = folder / "study.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    """The grid study solved by the default local process pool (2 workers)."""
    folder = tmp_path_factory.mktemp("local")
    return run_study(write_study(folder, GRID), out=folder / "out", workers=2), folder / "out"


def comparable(rows):
    """Rows without the timing column, which differs between any two runs."""
    return [{k: v for k, v in row.items() if k != "solve_seconds"} for row in rows]


# ------------------------------------------------------------------------------------------- the study file


def test_product_of_lists_ranges_and_grids(tmp_path):
    study = load_study(
        write_study(
            tmp_path,
            """scenario = "swap_a.toml"
[vary]
"robot2.base" = { x = { from = 60.0, to = 70.0, steps = 3 }, y = [0.0, 1.0] }
"schedule.clearance" = { from = 0.5, to = 2.0, steps = 4 }
"robot1.velocity_limit" = [[2.0, 3.0], [2.5, 4.0]]
""",
        )
    )
    cases = study.cases()
    assert len(study) == len(cases) == 6 * 4 * 2
    assert [a.key for a in study.axes] == ["robot2.base", "schedule.clearance", "robot1.velocity_limit"]
    assert study.axes[0].values[:3] == ([60.0, 0.0], [60.0, 1.0], [65.0, 0.0])
    assert study.axes[1].values == (0.5, 1.0, 1.5, 2.0)
    last = cases[-1]
    assert last.params == {"robot2.base": [70.0, 1.0], "schedule.clearance": 2.0, "robot1.velocity_limit": [2.5, 4.0]}
    assert last.data["robot2"]["base"] == [70.0, 1.0] and last.data["schedule"]["clearance"] == 2.0
    assert study.base["robot2"]["base"] == [68.6, -0.3]  # the base scenario is not modified
    assert len({c.key for c in cases}) == len(cases)


def test_seeds_draw_the_same_values_on_every_run(tmp_path):
    text = """scenario = "swap_a.toml"
seeds = 3
[vary]
"robot2.base" = { uniform = [[66.0, -2.0], [72.0, 2.0]] }
"schedule.clearance" = [0.0, 0.5]
"""
    first, second = (load_study(write_study(tmp_path, text)).cases() for _ in range(2))
    assert [c.params for c in first] == [c.params for c in second]
    assert [c.params["seed"] for c in first] == [0, 0, 1, 1, 2, 2]
    draws = [c.params["robot2.base"] for c in first]
    assert draws[0] == draws[1] and draws[0] != draws[2]  # one draw per seed, common to the other keys
    assert all(66.0 <= x <= 72.0 and -2.0 <= y <= 2.0 for x, y in draws)


@pytest.mark.parametrize(
    ("vary", "words"),
    [
        ('"robot3.base" = [[1.0, 2.0]]', "SECTION"),
        ('"robot1.colour" = [1]', "no key 'colour'"),
        ('"robot1.path.radius" = [1.0]', "does not exist"),
        ('"schedule.clearance" = { from = 0.0, to = 1.0 }', "must be a list, a range"),
        ('"schedule.clearance" = { from = 0.0, to = 1.0, steps = 0 }', "steps"),
        ('"schedule.clearance" = []', "no values"),
        ('"robot2.base" = { uniform = [[60.0, 0.0], [70.0, 1.0]] }', "needs seeds"),
    ],
)
def test_invalid_study_files_are_refused_with_a_reason(vary, words):
    with pytest.raises(StudyError, match=words):
        parse_study({"scenario": "swap_a.toml", "vary": {}} | _vary(vary), SWAP_A.parent)


@pytest.mark.parametrize(
    ("options", "words"),
    [({"dt": 1.0}, "dt must be"), ({"nlp": "sometimes"}, "nlp must be"), ({"columns": 3}, "may hold only")],
)
def test_invalid_solve_options_are_refused(options, words):
    with pytest.raises(StudyError, match=words):
        parse_study({"scenario": "swap_a.toml", "vary": {"schedule.clearance": [0.0]}, "solve": options}, SWAP_A.parent)


def _vary(line: str) -> dict:
    import tomllib

    return {"vary": tomllib.loads(line)}


def test_missing_scenario_file_is_a_study_error(tmp_path):
    with pytest.raises(StudyError, match="does not exist"):
        parse_study({"scenario": "nowhere.toml", "vary": {"schedule.clearance": [0.0]}}, tmp_path)


@pytest.mark.parametrize(
    ("text", "words"),
    [("n = " + "9" * 5000, "Exceeds the limit"), ("x = " + "[" * 1000, "nest too deep"), ("x = = 1", "not valid TOML")],
)
def test_a_hostile_study_file_is_one_sentence(tmp_path, text, words):
    """The study file is read like a scenario file (size cap, hostile TOML), as a StudyError."""
    path = tmp_path / "hostile.toml"
    path.write_text(text)
    with pytest.raises(StudyError, match=words):
        load_study(path)


# ---------------------------------------------------------------------------------------- the table and runs


@pytest.mark.slow
def test_the_table_has_one_row_per_case_with_status_and_reason(local_run):
    result, _ = local_run
    assert result.study.columns[:2] == ["robot2.base", "status"]
    assert result.study.columns[1:] == list(RESULT_COLUMNS)
    statuses = {tuple(r["robot2.base"]): r["status"] for r in result.rows}
    assert statuses == {
        (62.0, -3.0): "invalid",
        (62.0, 0.0): "invalid",
        (65.0, -3.0): "ok",
        (65.0, 0.0): "no_coordination",
        (68.0, -3.0): "ok",
        (68.0, 0.0): "ok",
    }
    for row in result.rows:
        if row["status"] == "ok":
            assert row["chart_lower_bound"] <= row["duration"] <= row["best_baseline"] + 1e-9
            assert row["lower_bound"] <= row["chart_lower_bound"] and row["method"]
        else:
            assert row["duration"] is None and row["message"]
    assert "collide at the goal" in result.rows[0]["message"]


@pytest.mark.slow
def test_parquet_and_csv_hold_the_same_rows(local_run):
    result, out = local_run
    parquet = pq.read_table(out / "results.parquet").to_pylist()
    csv_rows = read_csv(out / "results.csv")
    assert list(csv_rows[0]) == result.study.columns == pq.read_schema(out / "results.parquet").names
    assert len(parquet) == len(csv_rows) == len(result.rows) == 6
    for p, c in zip(parquet, csv_rows, strict=True):
        assert json.loads(c["robot2.base"]) == p["robot2.base"]  # JSON text in the CSV, numbers in Parquet
        assert all(isinstance(x, float) for x in p["robot2.base"])
        assert c["status"] == p["status"] and c["message"] == (p["message"] or "")
        for column in ("duration", "chart_lower_bound", "best_baseline", "solve_seconds"):
            assert (float(c[column]) if c[column] else None) == p[column]
    assert len(list((out / "cases").glob("*.json"))) == 6


@pytest.mark.slow
def test_a_rerun_solves_nothing_and_gives_the_same_table(local_run):
    result, out = local_run
    again = run_study(result.study, out=out, figures=False)
    assert again.solved == 0
    assert again.rows == result.rows


@pytest.mark.slow
def test_dask_local_cluster_gives_the_local_rows(local_run, tmp_path):
    distributed = pytest.importorskip("distributed")
    result, _ = local_run
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        assert len(client.scheduler_info()["workers"]) == 2
        remote = run_study(result.study, out=tmp_path, executor=client.get_executor(), figures=False)
    assert remote.solved == 6
    assert comparable(remote.rows) == comparable(result.rows)


def test_any_executor_and_no_output_folder(tmp_path):
    study = load_study(write_study(tmp_path, GRID.replace("[62.0, 65.0, 68.0]", "[62.0]")))
    with ThreadPoolExecutor(2) as executor:
        result = run_study(study, executor=executor)
    assert [r["status"] for r in result.rows] == ["invalid", "invalid"] and result.written == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["study.toml", "swap_a.toml"]


@pytest.mark.slow
@pytest.mark.parametrize("how", ["kill", "ctrl-c"])
def test_a_stopped_run_resumes_with_only_the_missing_cases(tmp_path, how):
    study = write_study(tmp_path, SOLVABLE)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "coordchart", "study", str(study), "--out", str(out), "--workers", "1"]
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}
    # SIGINT as a terminal has it: a parallel test worker may ignore it, and an ignored signal stays ignored in
    # the processes it starts.
    run = subprocess.Popen(
        command,
        cwd=ROOT,
        env=env,
        start_new_session=True,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 120
        while len(list((out / "cases").glob("*.json"))) < 2 and run.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        # SIGKILL: the command and its worker die as on a lost machine; SIGINT: Ctrl-C in a terminal (the group).
        os.killpg(run.pid, signal.SIGKILL if how == "kill" else signal.SIGINT)
        _, stderr = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            os.killpg(run.pid, signal.SIGKILL)
            run.wait()
    if how == "ctrl-c":
        assert run.returncode == 130 and "interrupted" in stderr and "rerun" in stderr
    before = {p.name: p.read_bytes() for p in (out / "cases").glob("*.json")}
    assert 2 <= len(before) < 6, "the run should be stopped part-way"
    assert not (out / "results.csv").exists()
    done = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert f"solved {6 - len(before)}, {len(before)} read from" in done.stdout
    after = {p.name: p.read_bytes() for p in (out / "cases").glob("*.json")}
    assert len(after) == 6 and all(after[name] == content for name, content in before.items())
    rows = read_csv(out / "results.csv")
    assert [r["status"] for r in rows] == ["ok"] * 6
    assert (out / "heatmap.png").stat().st_size > 0


def test_the_command_refuses_an_invalid_study(tmp_path):
    from coordchart.schedule.cli.main import main

    study = write_study(tmp_path, 'scenario = "swap_a.toml"\n[vary]\n"robot1.colour" = [1]\n')
    assert main(["study", str(study), "--out", str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------------------------- the figures


def fabricated(tmp_path, text: str, durations) -> StudyResult:
    """A study result with made-up rows (no solving), for the figure logic."""
    study = load_study(write_study(tmp_path, text))
    rows = []
    for case, duration in zip(study.cases(), durations, strict=True):
        row = dict.fromkeys(study.columns) | case.params
        status = "ok" if duration else "no_coordination"
        row.update(
            status=status,
            duration=duration,
            chart_lower_bound=duration and duration - 0.01,
            best_baseline=duration and duration + 0.01,
            lower_bound=duration and duration - 0.05,
        )
        rows.append(row)
    return StudyResult(study, rows, solved=len(rows))


def test_one_moving_component_of_a_point_is_a_line_plot(tmp_path):
    text = 'scenario = "swap_a.toml"\n[vary]\n"robot2.base" = [[60.0, 1.0], [65.0, 1.0], [70.0, 1.0]]\n'
    result = fabricated(tmp_path, text, [1.5, None, 1.4])
    numeric, other = dimensions(result, "mm")
    assert [d.label for d in numeric] == ["robot2.base x (mm)"] and other == 0
    assert [p.name for p in write_figures(result, tmp_path, "mm")] == ["line.png"]
    from matplotlib.figure import Figure

    ax = draw_line(result, numeric[0], Figure().add_subplot())
    assert ax.get_ylabel() == "duration (s)"
    assert {t.get_text() for t in ax.get_legend().get_texts()} >= {"coordchart", "best baseline", "chart lower bound"}
    # Where the best baseline equals coordchart's duration, its dashed line lies on top, not hidden beneath.
    lines = {line.get_label(): line for line in ax.get_lines()}
    ours, baseline = lines["coordchart"], lines["best baseline"]
    assert baseline.get_zorder() > ours.get_zorder() and baseline.get_linestyle() != ours.get_linestyle()


def test_two_scalar_keys_are_a_heat_map_and_three_are_no_figure(tmp_path):
    two = 'scenario = "swap_a.toml"\n[vary]\n"schedule.clearance" = [0.0, 0.5]\n"robot1.radius" = [1.0, 2.0]\n'
    result = fabricated(tmp_path, two, [1.5, 1.6, None, 1.7])
    assert [p.name for p in write_figures(result, tmp_path)] == ["heatmap.png"]
    three = two + '"robot2.radius" = [1.0, 2.0]\n'
    assert write_figures(fabricated(tmp_path, three, [1.5] * 8), tmp_path) == []


def test_deep_keys_and_list_items_are_set_in_place(tmp_path):
    text = 'scenario = "swap_a.toml"\n[vary]\n"robot1.path.blend" = [2.0]\n"robot1.path.points.1" = [[26.0, 37.0]]\n'
    (case,) = load_study(write_study(tmp_path, text)).cases()
    path = case.data["robot1"]["path"]
    assert path["blend"] == 2.0 and path["points"][1] == [26.0, 37.0] and path["points"][0] == [-14.14, 29.99]


def test_the_command_runs_on_a_dask_scheduler_address(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    from coordchart.schedule.cli.main import main

    study = write_study(tmp_path, GRID.replace("[62.0, 65.0, 68.0]", "[62.0]"))
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, protocol="tcp", dashboard_address=None
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://")
        code = main(["study", str(study), "--out", str(tmp_path / "out"), "--scheduler", cluster.scheduler_address])
    assert code == 0
    assert "2 cases (2 invalid); solved 2" in capsys.readouterr().out
    assert [r["status"] for r in read_csv(tmp_path / "out" / "results.csv")] == ["invalid", "invalid"]


@pytest.mark.slow
def test_an_unreachable_scheduler_is_one_sentence_and_exit_1(tmp_path, capsys, monkeypatch):
    pytest.importorskip("distributed")
    from coordchart.schedule.cli.main import main
    from coordchart.schedule.study import command as study_cli

    monkeypatch.setattr(study_cli, "SCHEDULER_TIMEOUT", "1s")
    study = write_study(tmp_path, GRID.replace("[62.0, 65.0, 68.0]", "[62.0]"))
    code = main(["study", str(study), "--out", str(tmp_path / "out"), "--scheduler", "tcp://127.0.0.1:9"])
    assert code == 1 and "cannot reach the Dask scheduler" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("vary", "seeds", "says"),
    [
        ({"schedule.clearance": {"from": 0.1, "to": 1.0, "steps": 10**13}}, None, "10000000000000 cases"),
        (
            {"robot2.base": {"x": {"from": 50, "to": 60, "steps": 10**5}, "y": {"from": 0, "to": 1, "steps": 10**5}}},
            None,
            "",
        ),
        ({"schedule.clearance": [0.5]}, 10**9, "1000000000 cases"),
        (
            {
                "schedule.clearance": {"from": 0.1, "to": 1.0, "steps": 1000},
                "robot1.radius": {"from": 0, "to": 1, "steps": 1000},
            },
            None,
            "",
        ),
    ],
    ids=["steps", "grid", "seeds", "product"],
)
def test_a_study_too_large_is_refused_before_any_case_is_made(vary, seeds, says):
    data = {"scenario": "transit_a.toml", "vary": vary, **({"seeds": seeds} if seeds else {})}
    with pytest.raises(StudyError, match=rf"{says}.*more than the 100000 a study may hold"):
        parse_study(data, bundled_scenario_path("transit_a").parent)
