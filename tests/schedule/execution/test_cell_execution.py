"""Executing a cell of more than two arms: handshakes that keep every pair clear and cannot deadlock, replays
under random faults, the interlock of practice, and the ROS 2 export of every arm."""

from __future__ import annotations

import json
import zlib

import numpy as np
import pytest
from coordchart.chart.cell import bundled_cell_path
from coordchart.schedule.cli.main import main
from coordchart.schedule.execution.handshakes import Handshake, wait_for_cycle
from coordchart.schedule.execution.replay import Faults, replay
from coordchart.schedule.pipeline.cell import _blocking_pairs, _start_times
from coordchart.schedule.planning.baselines import unsafe_boxes
from support.cells import planned_cell as planned

SOLVABLE = ("conveyor3", "table4", "ring6", "line8")
#: Random fault draws replayed with handshakes on each bundled cell.
DRAWS = 1000


def _handshake(waiting: int, until: int, wait_s: float, passed_s: float) -> Handshake:
    return Handshake(waiting, until, wait_s, passed_s, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("name", SOLVABLE)
def test_every_box_of_every_chart_lies_in_a_handshake_quadrant(name):
    """Each box of the chart screen is forbidden by some handshake of its pair: whatever the timing, an execution
    that respects them is off every obstacle (checked box by box, apart from how the handshakes were merged)."""
    plan = planned(name)
    found = plan.handshakes
    for (i, j), chart in plan.charts.items():
        boxes = unsafe_boxes(chart, (plan.motion.laws[i], plan.motion.laws[j]))
        # Robot j held below wait_s while robot i is short of passed_s, or robot i held while robot j is short.
        j_held = [(h.wait_s, h.passed_s) for h in found if (h.waiting, h.until) == (j + 1, i + 1)]
        i_held = [(h.wait_s, h.passed_s) for h in found if (h.waiting, h.until) == (i + 1, j + 1)]
        for b in range(len(boxes.s1_low)):
            by_j = any(w <= boxes.s2_low[b] and p >= boxes.s1_high[b] for w, p in j_held)
            by_i = any(w <= boxes.s1_low[b] and p >= boxes.s2_high[b] for w, p in i_held)
            assert by_j or by_i, (i, j, b)


@pytest.mark.parametrize("name", SOLVABLE)
def test_the_waits_form_no_cycle_and_a_start_time_plan_meets_every_one_before_it_is_needed(name):
    """Arms on their own laws from start times chosen against the chart screen pass every box: each wait comes
    after what it waits for. The time-domain NLP's plan (around the table) grazes the obstacles and may cut a
    box's corner, where on time its arm slows a little; its waits form no cycle all the same."""
    for plan in (planned(name), planned(name, nlp="never")):
        found = plan.handshakes
        assert found and wait_for_cycle(found) is None
        if plan.provenance.method == "start times":
            assert min(h.slack for h in found) > 0.0


def test_a_cycle_of_waits_is_found_and_a_chain_is_not():
    cycle = [_handshake(1, 2, 0.3, 0.6), _handshake(2, 3, 0.4, 0.7), _handshake(3, 1, 0.2, 0.5)]
    assert wait_for_cycle(cycle) == [1, 2, 3]
    # Robot 1 waits beyond the point robot 3 waits for: robot 3 gets there first, no cycle.
    assert wait_for_cycle([*cycle[:2], _handshake(3, 1, 0.2, 0.25)]) is None
    assert wait_for_cycle(cycle[:2]) is None


@pytest.mark.slow
@pytest.mark.parametrize("name", SOLVABLE)
def test_random_faults_with_handshakes_never_collide_or_deadlock(name):
    plan = planned(name)
    cell = plan.cell
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    faults = Faults.random(rng, DRAWS, plan.duration, arms=cell.size)
    runs = replay(cell, plan.motion, faults, plan.handshakes, pairs=sorted(plan.charts))
    assert runs.min_clearance.min() >= cell.clearance
    assert np.isfinite(runs.cycle_time).all()
    assert (runs.s[-1] >= 1.0 - 1e-9).all()
    # The same faults without handshakes collide in some runs: the handshakes are what keeps them clear.
    some = Faults(faults.delay[:30], faults.share[:30], faults.pauses[:30])
    timed = replay(cell, plan.motion, some, None, pairs=sorted(plan.charts))
    assert timed.min_clearance.min() < cell.clearance


def test_a_late_arm_collides_timed_and_is_held_by_its_handshakes():
    plan = planned("table4")
    late = Faults.late(1, [0.1], arms=4)
    pairs = sorted(plan.charts)
    assert replay(plan.cell, plan.motion, late, pairs=pairs).min_clearance[0] < plan.cell.clearance
    held = replay(plan.cell, plan.motion, late, plan.handshakes, pairs=pairs)
    assert held.min_clearance[0] >= plan.cell.clearance


def test_the_interlock_runs_where_a_ranking_of_the_arms_exists_and_is_slower():
    for name in ("conveyor3", "line8"):
        value, order = planned(name).baselines["interlock"]
        assert value is not None and value >= planned(name).duration
        assert sorted(order) == list(range(1, planned(name).cell.size + 1))
    # Around the table every ranking leaves some pair's goal inside the other arm's zone.
    assert planned("table4").baselines["interlock"] == (None, ())


def test_no_start_times_name_the_pairs_whose_orders_form_a_cycle():
    """Robot 1 before 2, 2 before 3, 3 before 1 (each forced by an interval open to one side); pair (3, 4) can go
    either way and is not named."""
    durations = np.ones(5)
    unsafe = {
        (0, 1): [(-np.inf, 0.5)],
        (1, 2): [(-np.inf, 0.5)],
        (0, 2): [(-0.5, np.inf)],
        (3, 4): [(-0.2, 0.2)],
    }
    assert _start_times(durations, unsafe) is None
    assert _blocking_pairs(durations, unsafe) == [(0, 1), (0, 2), (1, 2)]


@pytest.mark.slow
def test_solve_writes_handshakes_and_one_ros_topic_per_arm(tmp_path):
    pytest.importorskip("rosbags")
    from rosbags.rosbag2 import Reader

    path = bundled_cell_path("table4")
    out, ros = tmp_path / "out", tmp_path / "ros"
    assert main(["solve", str(path), "--out", str(out), "--no-figures", "--handshakes", "--ros", str(ros)]) == 0
    document = json.loads((out / "handshakes.json").read_text())
    assert document["timing_margin"] == pytest.approx(json.loads((out / "summary.json").read_text())["timing_margin"])
    entry = document["handshakes"][0]
    assert set(entry) == {"waiting", "wait_at", "until", "passed"}
    assert {entry["waiting"], entry["until"]} <= {1, 2, 3, 4}
    with Reader(ros / "bag") as reader:
        topics = sorted(connection.topic for connection in reader.connections)
    assert topics == ["/cell/joint_trajectory"] + [f"/robot{k}/joint_trajectory" for k in range(1, 5)]
    assert sorted(p.name for p in ros.glob("*.yaml")) == ["cell.yaml"] + [f"robot{k}.yaml" for k in range(1, 5)]


@pytest.mark.slow
def test_replay_of_a_cell_exits_4_timed_and_0_with_handshakes(tmp_path, capsys):
    path = str(bundled_cell_path("table4"))
    assert main(["replay", path, "--out", str(tmp_path / "timed"), "--delay", "robot2:0.1"]) == 4
    assert main(["replay", path, "--out", str(tmp_path / "held"), "--delay", "robot2:0.1", "--handshakes"]) == 0
    summary = json.loads((tmp_path / "held" / "summary.json").read_text())
    assert len(summary["robots"]) == 4 and not summary["collided"]
    assert summary["handshakes"] == len(planned("table4").handshakes)
    assert main(["replay", path, "--out", str(tmp_path / "x"), "--delay", "robot5:0.1"]) == 2
    assert "--delay robot5:0.1: the scenario has robot1 to robot4" in capsys.readouterr().err
