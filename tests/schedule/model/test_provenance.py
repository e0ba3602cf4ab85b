"""How a schedule was made (schedule.model.provenance): labels, the short method, the summary's list."""

from __future__ import annotations

from coordchart.schedule.model.provenance import Provenance, Step
from hypothesis import given
from hypothesis import strategies as st


def test_a_baseline_is_one_step_labelled_by_its_name():
    made = Provenance.start("min_delay_robot1_first")
    assert made.label == made.method == "min_delay_robot1_first"
    assert made.as_list() == [{"step": "min_delay_robot1_first"}]


def test_a_chain_keeps_its_steps_in_order_and_names_its_last():
    made = (
        Provenance.start("search", route="1-2")
        .then("path-rate NLP", chart_offset=0.002)
        .then("time-domain NLP", chart_offset=0.00025)
    )
    assert made.method == "time-domain NLP"
    assert (
        made.label == "search (route 1-2) > path-rate NLP (chart_offset 0.002) > time-domain NLP (chart_offset 0.00025)"
    )
    assert made.as_list() == [
        {"step": "search", "route": "1-2"},
        {"step": "path-rate NLP", "chart_offset": 0.002},
        {"step": "time-domain NLP", "chart_offset": 0.00025},
    ]


def test_a_blend_refines_the_last_step_and_keeps_its_method():
    made = Provenance.start("x").then("time-domain NLP", chart_offset=0.002).refined(blend=0.5)
    assert made.method == "time-domain NLP"
    assert made.steps[-1] == Step("time-domain NLP", (("chart_offset", 0.002), ("blend", 0.5)))


offsets = st.lists(st.sampled_from([0.015, 0.006, 0.002, 0.001, 0.00025]), min_size=1, max_size=4)


@given(offsets, offsets)
def test_different_chains_have_different_labels(first, second):
    """Labels are the keys of summary.json's candidates and rejected: equal exactly when the chains are."""

    def chain(values: list[float]) -> Provenance:
        made = Provenance.start("search", route="1-2")
        for value in values:
            made = made.then("path-rate NLP", chart_offset=value)
        return made

    assert (chain(first).label == chain(second).label) == (first == second)
