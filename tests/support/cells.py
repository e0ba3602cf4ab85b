"""Shared factories: bundled scenarios, their charts and solve results (built once per session)."""

from __future__ import annotations

import copy
import functools
import json
import tomllib
from pathlib import Path

from coordchart.chart import build_chart, bundled_scenario_path, bundled_scenarios, load_scenario, parse_scenario

#: The repository's top folder (examples, notebooks, docs).
ROOT = Path(__file__).resolve().parents[2]
#: The stand-alone trajectory checker, run as a script by the tests that audit exported files.
INDEPENDENT_CHECK = Path(__file__).with_name("independent_check.py")

FEASIBLE = [name for name in bundled_scenarios() if name != "deadlock"]


@functools.cache
def scenario(name: str):
    """A bundled scenario by name."""
    return load_scenario(bundled_scenario_path(name))


@functools.cache
def chart_of(name: str):
    """The default chart of a bundled scenario."""
    return build_chart(scenario(name))


@functools.cache
def solved(name: str, nlp: str = "auto", effort: str = "default"):
    """The solve result of a bundled scenario."""
    from coordchart.schedule import solve

    return solve(scenario(name), nlp=nlp, effort=effort)


def scenario_data(name: str) -> dict:
    """A bundled scenario as a fresh mutable mapping, for building variants."""
    return copy.deepcopy(tomllib.loads(bundled_scenario_path(name).read_text()))


def variant(name: str, **changes) -> object:
    """A bundled scenario with ``section.key=value`` style changes applied (``robot2__base=[...]``)."""
    data = scenario_data(name)
    for dotted, value in changes.items():
        section, key = dotted.split("__")
        data[section][key] = value
    return parse_scenario(data, name=f"{name}_variant")


def toml_text(data: dict) -> str:
    """A TOML text for plain nested tables of numbers, strings, booleans and lists."""

    def value(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return {float("inf"): "inf", float("-inf"): "-inf"}.get(v, "nan" if v != v else repr(v))
        if isinstance(v, str):
            return json.dumps(v)  # a JSON string is a TOML basic string, escapes included
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return str(v)

    return "\n".join(
        f"[{name}]\n" + "\n".join(f"{k} = {value(v)}" for k, v in table.items()) for name, table in data.items()
    )


@functools.cache
def planned_cell(name: str, nlp: str = "auto"):
    """The plan of a bundled cell of more than two arms (``solve_cell``)."""
    from coordchart.chart.cell import bundled_cell_path, load_cell
    from coordchart.schedule.pipeline.cell import solve_cell

    return solve_cell(load_cell(bundled_cell_path(name)), nlp=nlp)
