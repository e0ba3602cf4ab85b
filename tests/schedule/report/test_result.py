"""The result object (schedule.report): a short repr, the two bounds by name, summary.json's layout."""

from __future__ import annotations

import io
import itertools
import json

import pytest
from support.cells import FEASIBLE, solved


def test_repr_is_a_few_lines_naming_the_schedule_and_its_bounds():
    result = solved("transit_b")
    shown = repr(result)
    assert len(shown.splitlines()) <= 5 and len(shown) < 600
    assert f"{result.duration:.4f} s by {result.method}" in shown
    assert f"chart {result.chart_lower_bound:.4f} s" in shown and f"arms alone {result.arms_alone_bound:.4f} s" in shown


def test_the_two_bounds_are_named_apart_and_ordered():
    result = solved("transit_b")
    assert result.arms_alone_bound == max(result.robot_durations)
    assert result.arms_alone_bound <= result.chart_lower_bound <= result.duration


def test_summary_keeps_the_contract_keys_and_adds_the_provenance():
    result = solved("transit_b")
    summary = json.loads(json.dumps(result.summary()))
    assert summary["schema_version"] == 3
    assert summary["lower_bound"] == round(result.arms_alone_bound, 9)
    assert summary["chart_lower_bound"] == round(result.chart_lower_bound, 9)
    assert summary["method"] == result.method == summary["provenance"][-1]["step"]
    assert list(summary["candidates"]) == [c.provenance.label for c in result.candidates]


@pytest.mark.slow
def test_min_clearance_is_the_certified_one_and_the_sampled_one_is_named_as_such():
    """At a coarse step the closest approach falls between rows: min_clearance still holds it."""
    from coordchart.schedule import solve
    from coordchart.schedule.checking.verify import link_surface_distance, verify_motion
    from support.cells import scenario

    result = solve(scenario("corridor"), dt=0.02)
    summary = result.summary()
    sampled = float(link_surface_distance(result.scenario, result.trajectory.q).min())
    assert summary["sampled_min_clearance"] == sampled
    assert summary["min_clearance"] <= verify_motion(result.scenario, result.best.motion).min_clearance
    assert summary["min_clearance"] < sampled


def test_a_chart_saved_with_default_settings_keeps_its_legend_whole():
    import matplotlib

    matplotlib.use("Agg")
    ax = solved("transit_b").plot_chart()
    figure = ax.figure
    figure.canvas.draw()
    legend = ax.get_legend().get_window_extent()
    assert figure.bbox.x0 <= legend.x0 and legend.x1 <= figure.bbox.x1 and legend.y0 >= figure.bbox.y0


def _inside(figure, box) -> bool:
    return (
        figure.bbox.x0 <= box.x0 and box.x1 <= figure.bbox.x1 and figure.bbox.y0 <= box.y0 and box.y1 <= figure.bbox.y1
    )


@pytest.mark.slow
@pytest.mark.parametrize("name", FEASIBLE)
def test_the_written_figures_fixed_layouts_hold_their_legends_titles_and_labels(name):
    """The command's figures are laid out by fixed margins (drawn once, not measured): every legend, title and
    tick label of every bundled cell's figures lies inside the picture, and no two plots overlap."""
    from coordchart.schedule.io.files import new_figure
    from coordchart.schedule.report.result import CHART_LAYOUT, JOINTS_LAYOUT

    result = solved(name)
    figure, ax = new_figure(CHART_LAYOUT)
    result.plot_chart(ax)
    renderer = figure._get_renderer()
    assert _inside(figure, ax.get_legend().get_window_extent(renderer))
    assert _inside(figure, ax.get_tightbbox(renderer))
    figure, axes = new_figure(JOINTS_LAYOUT)
    result.plot_joints(axes)
    renderer = figure._get_renderer()
    boxes = [ax.get_tightbbox(renderer) for ax in axes.ravel()]
    assert all(_inside(figure, box) for box in boxes)
    assert _inside(figure, figure.legends[0].get_window_extent(renderer))
    for first, second in itertools.combinations(boxes, 2):
        assert not first.overlaps(second)


def test_the_smoothed_joint_profiles_are_asked_for_by_name():
    import matplotlib

    matplotlib.use("Agg")
    result = solved("transit_b")
    with pytest.raises(ValueError, match="no jerk-limited schedule to draw"):
        result.plot_joints(smooth=True)


@pytest.mark.slow
def test_the_smoothed_joint_profiles_draw_the_jerk_limited_motion():
    import matplotlib
    import numpy as np
    from coordchart.schedule import solve
    from support.cells import scenario

    matplotlib.use("Agg")
    result = solve(scenario("transit_b"), smooth=True)
    drawn = result.plot_joints(smooth=True)[2, 0].lines[0].get_ydata()  # robot 1 joint 1 acceleration
    assert np.array_equal(drawn, result.jerk.candidate.trajectory.qdd[:, 0])
    assert not np.array_equal(result.plot_joints()[2, 0].lines[0].get_ydata(), drawn)


def test_a_prepared_figure_is_the_next_of_its_layout_and_only_that_one():
    """The figure worker makes its figures while it waits: the next figure of that layout is the one made, the
    one after it a new one, and a pyplot figure (a notebook's) is never taken from the prepared ones."""
    import matplotlib.pyplot as plt
    from coordchart.schedule.io import files
    from coordchart.schedule.report.result import CHART_LAYOUT, JOINTS_LAYOUT

    files.prepare_figures([JOINTS_LAYOUT, CHART_LAYOUT])
    try:
        joints, chart = (files._PREPARED[layout][0] for layout in (JOINTS_LAYOUT, CHART_LAYOUT))
        assert files.new_figure(JOINTS_LAYOUT)[0] is joints
        assert files.new_figure(JOINTS_LAYOUT)[0] is not joints
        shown = files.new_figure(CHART_LAYOUT, pyplot=True)[0]
        plt.close(shown)
        assert shown is not chart
        assert files.new_figure(CHART_LAYOUT)[0] is chart
    finally:
        files.drop_prepared_figures()


def test_ticks_made_ahead_draw_the_bytes_of_a_figure_made_now():
    """The worker makes its figures' ticks while it waits; a figure drawn from them is the one drawn afresh."""
    import matplotlib
    from coordchart.schedule.io import files
    from coordchart.schedule.report.result import CHART_LAYOUT, JOINTS_LAYOUT

    matplotlib.use("Agg")
    result = solved("transit_b")
    fresh, ahead = {}, {}
    for path, write in result.figures("."):
        fresh[path.name] = _png(write)
        files.prepare_figures([JOINTS_LAYOUT, CHART_LAYOUT])
        try:
            axes = files._PREPARED[JOINTS_LAYOUT][1]
            steps = sum(1 for _ in files.readied_ticks())
            assert steps == 2 * (1 + axes.size)  # both axes of the chart and of every joints plot
            assert all(len(ax.yaxis.majorTicks) == files.TICKS_AHEAD for ax in axes.flat)
            ahead[path.name] = _png(write)
        finally:
            files.drop_prepared_figures()
    assert ahead == fresh


def _png(write) -> bytes:
    buffer = io.BytesIO()
    write(buffer)
    return buffer.getvalue()


def test_a_layout_given_lists_is_the_layout_of_tuples():
    from coordchart.schedule.io.files import FigureLayout

    given = FigureLayout([2, 1], [6.0, 4.0], [["left", 0.1], ["right", 0.9]])
    assert given == FigureLayout((2, 1), (6.0, 4.0), (("left", 0.1), ("right", 0.9)))
    assert hash(given) == hash(FigureLayout((2, 1), (6.0, 4.0), (("left", 0.1), ("right", 0.9))))
