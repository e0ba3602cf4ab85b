"""Planning cells of more than two arms: start times verified pair by pair, against brute force and the baselines,
and the time-domain NLP's refinement."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from coordchart.chart.cell import bundled_cell_path, load_cell
from coordchart.schedule.cli.main import main
from coordchart.schedule.io.files import CSV_COLUMNS, csv_columns
from coordchart.schedule.model.motion import CurveMotion
from coordchart.schedule.pipeline.cell import (
    EDGE,
    _merged,
    _min_delay_finish,
    _relative_ok,
    _start_times,
)
from hypothesis import example, given, settings
from hypothesis import strategies as st
from support.cells import planned_cell as planned
from support.independent_check import audit

SOLVABLE = ("conveyor3", "table4", "ring6", "line8")


@pytest.mark.parametrize("name", SOLVABLE)
def test_every_bundled_cell_gets_a_schedule_verified_for_every_pair(name):
    plan = planned(name)
    assert set(plan.verification) == set(plan.cell.pairs())
    assert all(check.passed for check in plan.verification.values())
    assert plan.min_clearance >= plan.cell.clearance
    assert plan.chart_lower_bound <= plan.duration
    # The proven bound holds every arm alone; each arm's own law is at or above its proven bound.
    assert plan.chart_lower_bound >= max(plan.robot_bounds)
    assert all(b <= t for b, t in zip(plan.robot_bounds, plan.robot_durations, strict=True))
    for value, _ in plan.baselines.values():
        assert value is None or plan.duration <= value


@pytest.mark.parametrize("name", SOLVABLE[:3])
def test_the_exported_cell_passes_the_independent_audit(name, tmp_path):
    path = bundled_cell_path(name)
    assert main(["solve", str(path), "--out", str(tmp_path), "--no-figures"]) == 0
    assert audit(path, tmp_path) == []
    summary = json.loads((tmp_path / "summary.json").read_text())
    cell = load_cell(path)
    assert summary["arms"] == cell.size
    assert len(summary["robot_optimal_durations"]) == len(summary["start_times"]) == cell.size
    assert len(summary["robot_lower_bounds"]) == cell.size
    assert [pair["robots"] for pair in summary["pairs"]] == [[i + 1, j + 1] for i, j in cell.pairs()]
    assert (tmp_path / "trajectory.csv").read_text().splitlines()[0] == csv_columns(cell.size)


def test_the_time_domain_nlp_refines_the_table_below_its_start_times():
    """Around the table the start-time schedule leaves 0.8 % to the chart bound; one time law per arm closes most of
    it. Where the bound on the grid leaves nothing to gain (conveyor3, ring6, line8) the start times stay."""
    refined, start_times = planned("table4"), planned("table4", nlp="never")
    assert refined.provenance.method == "time-domain NLP"
    assert start_times.provenance.method == "start times"
    assert refined.chart_lower_bound <= refined.duration < start_times.duration
    assert refined.optimality_gap < 0.5 * start_times.optimality_gap
    for name in ("conveyor3", "ring6", "line8"):
        assert planned(name).provenance.method == "start times"


@pytest.mark.slow
def test_an_nlp_curve_without_a_time_law_leaves_the_start_times(monkeypatch):
    """Where the NLP's curve cannot be timed (a law that stalls), the verified start-time schedule stands."""
    from coordchart.errors import PlanningError
    from coordchart.schedule.pipeline import cell_nlp

    def stalls(*_args, **_kwargs):
        raise PlanningError("the time law stalls")

    monkeypatch.setattr(cell_nlp, "time_curve", stalls)
    start_times = planned("table4", nlp="never")
    assert cell_nlp.refined_plan(start_times) is start_times


@given(st.lists(st.floats(1e-12, 1.0), min_size=1, max_size=20))
@settings(max_examples=30, deadline=None)
def test_each_arm_of_the_nlp_curve_reaches_a_position_when_its_progress_says(levels):
    """``CurveArmLaw.time_at`` (the closed-form root on the curve, then the time law) against the motion's own
    progress sampled every 10 microseconds: the first sample at or past each level lies within one step of it."""
    motion = planned("table4").motion
    assert isinstance(motion, CurveMotion)
    times = np.arange(0.0, motion.duration + 1e-5, 1e-5)
    s = motion.progress(times)[0]
    for arm, law in enumerate(motion.laws):
        for level in levels:
            first = times[np.argmax(s[:, arm] >= level)]
            assert abs(law.time_at(level) - first) <= 1e-5 + 1e-9


def test_a_cell_waits_where_its_arms_cross():
    """On conveyor3 robot 2 and robot 3 cross each other's paths: one starts later."""
    assert max(planned("conveyor3").start_times) > 0.05


def test_a_cell_with_a_deadlocked_pair_exits_3_naming_it(tmp_path, capsys):
    assert main(["solve", str(bundled_cell_path("deadlock3")), "--out", str(tmp_path / "out")]) == 3
    assert "robot 1 and robot 2: no monotone collision-free coordination exists" in capsys.readouterr().err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_options_a_cell_does_not_take_yet_exit_2(tmp_path, capsys):
    assert main(["solve", str(bundled_cell_path("table4")), "--out", str(tmp_path), "--smooth"]) == 2
    assert "--smooth cannot be used with a cell" in capsys.readouterr().err


def test_two_arm_csv_columns_are_unchanged():
    assert csv_columns(2) == CSV_COLUMNS


@st.composite
def unsafe_sets(draw):
    """Random durations of 3 or 4 arms and unsafe relative-start intervals for some pairs."""
    n = draw(st.integers(3, 4))
    durations = np.array([draw(st.floats(0.2, 1.0)) for _ in range(n)])
    unsafe = {}
    for i, j in itertools.combinations(range(n), 2):
        if draw(st.booleans()):
            a = draw(st.floats(-1.0, 0.8))
            unsafe[(i, j)] = _merged([(a, a + draw(st.floats(0.05, 0.6)))])
    return durations, unsafe


@settings(max_examples=60, deadline=None)
@given(unsafe_sets())
# Programs on which HiGHS, in seconds, stopped 1e-6 (its MIP tolerance) off a row and then called it a solve error.
@example(
    (
        np.array([0.75, 0.25, 0.8125, 0.5]),
        {
            (0, 1): [(0.0, 0.5)],
            (0, 2): [(-1.0, -0.5)],
            (0, 3): [(0.0, 0.5)],
            (1, 3): [(-0.4375, 0.0625)],
            (2, 3): [(0.0, 0.0546875)],
        },
    )
)
@example((np.array([0.5, 0.5, 0.5, 0.25]), {(1, 2): [(-1 / 3, 0.0)]}))
@example(
    (
        np.array([0.83818475, 0.52343076, 0.45902482]),
        {
            (0, 1): [(-5.778033455207452e-18, 0.34185756992283967)],
            (0, 2): [(-0.6801176920539576, -0.4278308029250064)],
            (1, 2): [(0.035199316514557655, 0.399751164018332)],
        },
    )
)
@example((np.array([1.0, 1.0, 1.0, 0.5]), {(0, 2): [(0.0, 0.5)], (2, 3): [(-1e-05, 0.49999)]}))
def test_the_start_times_are_clear_and_no_order_of_minimum_delays_finishes_sooner(case):
    """Brute force over every order of minimum delays (each arm at the least clear time after the one before):
    the program's makespan is never above any of them, and its start times avoid every unsafe interval."""
    durations, unsafe = case
    starts = _start_times(durations, unsafe)
    assert starts is not None  # starting the arms one after the other always works here
    makespan = float((starts + durations).max())
    for i, j in itertools.combinations(range(len(durations)), 2):
        assert _relative_ok(unsafe, i, j, starts[i], starts[j])
    for order in itertools.permutations(range(len(durations))):
        finish = _min_delay_finish(order, durations, unsafe)
        # The program keeps EDGE clear of every interval end; minimum delays start on the ends themselves.
        assert finish is None or makespan <= finish + len(durations) * EDGE
