"""Cells of more than two arms: the file's robot tables, every pair's chart, ``check`` and ``chart`` on them."""

from __future__ import annotations

import json

import numpy as np
import pytest
from coordchart.chart import ScenarioError, build_chart
from coordchart.chart.cell import MAX_ARMS, bundled_cell_path, bundled_cells, load_cell, pair_charts, parse_cell
from coordchart.schedule.cli.main import main
from support.cells import scenario_data, toml_text


def cell_data(arms: int) -> dict:
    """transit_a's two arms, then copies of robot 2 shifted along x far enough to meet no one."""
    data = scenario_data("transit_a")
    for k in range(3, arms + 1):
        robot = dict(data["robot2"])
        robot["base"] = [robot["base"][0] + 200.0 * (k - 2), robot["base"][1]]
        path = dict(robot["path"])
        for key in ("start", "via", "end"):
            if key in path:
                path[key] = [path[key][0] + 200.0 * (k - 2), path[key][1]]
        if "points" in path:
            path["points"] = [[x + 200.0 * (k - 2), y] for x, y in path["points"]]
        robot["path"] = path
        data[f"robot{k}"] = robot
    return data


def test_every_bundled_cell_is_valid_and_has_interacting_pairs():
    assert {"conveyor3", "table4", "ring6"} <= set(bundled_cells())
    for name in bundled_cells():
        cell = load_cell(bundled_cell_path(name))
        assert cell.size > 2
        assert cell.pairs() == [(i, j) for i in range(cell.size) for j in range(i + 1, cell.size)]
        charts = pair_charts(cell, columns=101)
        assert any(not chart.is_free() for _, chart in charts)


def test_a_pair_of_a_cell_is_the_two_arm_scenario_of_its_robots_in_order():
    cell = parse_cell(cell_data(3))
    pair = cell.pair(0, 2)
    assert [robot.arm.name for robot in pair.robots] == ["robot1", "robot3"]
    assert pair.clearance == cell.clearance
    two_arm = parse_cell(cell_data(2)).pair(0, 1)
    chart, reference = build_chart(cell.pair(0, 1), columns=51), build_chart(two_arm, columns=51)
    assert all(np.array_equal(a, b) for a, b in zip(chart.intervals, reference.intervals, strict=True))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.update(robot0=d.pop("robot3")), "robot0: robots are numbered from 1"),
        (lambda d: d.update(robot4=d.pop("robot3")), "robot3 is missing"),
        (lambda d: d.pop("robot2"), "robot2 is missing"),
        (lambda d: [d.pop("robot2"), d.pop("robot3")], "2 to 16 robots"),
        (lambda d: d.update(robot01=d.pop("robot3")), "unknown section 'robot01'"),
        (lambda d: d.update(robots={}), "unknown section 'robots'"),
    ],
)
def test_robots_numbered_other_than_1_to_n_are_refused_naming_the_table(change, message):
    data = cell_data(3)
    change(data)
    with pytest.raises(ScenarioError, match=message):
        parse_cell(data)


def test_more_robots_than_a_cell_holds_are_refused():
    with pytest.raises(ScenarioError, match=f"2 to {MAX_ARMS} robots"):
        parse_cell(cell_data(MAX_ARMS + 1))


def test_two_arms_that_collide_at_the_all_start_configuration_are_refused_naming_both():
    data = cell_data(3)
    data["robot3"] = dict(data["robot1"])
    with pytest.raises(ScenarioError, match=r"robot1 and robot3 collide at the start \(every arm at s = 0\)"):
        parse_cell(data)


def test_a_bad_key_of_a_third_robot_names_it():
    data = cell_data(3)
    data["robot3"]["links"] = [30.0, -1.0]
    with pytest.raises(ScenarioError, match="robot3: key 'links'"):
        parse_cell(data)


def test_check_and_chart_take_a_cell_and_chart_writes_every_pair(tmp_path, capsys):
    path = bundled_cell_path("table4")
    assert main(["check", str(path)]) == 0
    assert "ok: table4 is a valid scenario (4 arms)" in capsys.readouterr().out
    out = tmp_path / "out"
    assert main(["chart", str(path), "--out", str(out)]) == 0
    document = json.loads((out / "charts.json").read_text())
    assert [pair["robots"] for pair in document["pairs"]] == [[1, 2], [1, 3], [1, 4], [2, 3], [2, 4], [3, 4]]
    reference = build_chart(load_cell(path).pair(1, 3)).to_json()
    assert {key: document["pairs"][4][key] for key in reference} == reference
    assert (out / "charts.png").stat().st_size > 0
    assert not (out / "chart.json").exists()


def test_an_invalid_cell_exits_2_and_writes_nothing(tmp_path, capsys):
    data = cell_data(3)
    data.update(robot5=data.pop("robot3"))
    path = tmp_path / "cell.toml"
    path.write_text(toml_text(data))
    out = tmp_path / "out"
    assert main(["chart", str(path), "--out", str(out)]) == 2
    assert "robot3 is missing" in capsys.readouterr().err
    assert not out.exists() or not any(out.iterdir())
