"""coordchart: minimum-time collision-free coordination of two SCARA arms on designated paths.

>>> import coordchart
>>> scenario = coordchart.load_scenario(coordchart.bundled_scenario_path("swap_b"))  # doctest: +SKIP
>>> result = coordchart.solve(scenario)  # doctest: +SKIP
>>> result.duration, result.method  # doctest: +SKIP

The geometry (arms, paths, virtual obstacles, the chart) lives in
:mod:`coordchart.chart`, the planning in :mod:`coordchart.schedule`. The names
below are loaded on first use, so ``import coordchart`` (and the command line's
``--version``) costs nothing until then.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

# Absolute, unlike the rest of the package: test runners import this file by its path, outside the package.
from coordchart.version import coordchart_version

#: Public name -> the module that defines it.
_EXPORTS = {
    "load_scenario": "coordchart.chart.scenario",
    "parse_scenario": "coordchart.chart.scenario",
    "bundled_scenario_path": "coordchart.chart.scenario",
    "bundled_scenarios": "coordchart.chart.scenario",
    "Scenario": "coordchart.chart.scenario",
    "CoordChartError": "coordchart.errors",
    "ScenarioError": "coordchart.errors",
    "ScenarioWarning": "coordchart.errors",
    "NoCoordinationError": "coordchart.errors",
    "PlanningError": "coordchart.errors",
    "OutputError": "coordchart.errors",
    "solve": "coordchart.schedule.pipeline.solve",
    "Result": "coordchart.schedule.report.result",
}

__all__ = [
    "CoordChartError",
    "NoCoordinationError",
    "OutputError",
    "PlanningError",
    "Result",
    "Scenario",
    "ScenarioError",
    "ScenarioWarning",
    "__version__",
    "bundled_scenario_path",
    "bundled_scenarios",
    "load_scenario",
    "parse_scenario",
    "solve",
]

if TYPE_CHECKING:
    __version__: str

    from .chart.scenario import Scenario, bundled_scenario_path, bundled_scenarios, load_scenario, parse_scenario
    from .errors import (
        CoordChartError,
        NoCoordinationError,
        OutputError,
        PlanningError,
        ScenarioError,
        ScenarioWarning,
    )
    from .schedule.pipeline.solve import solve
    from .schedule.report.result import Result


def __getattr__(name: str) -> Any:
    if name == "__version__":
        globals()[name] = coordchart_version()
        return globals()[name]
    if name in _EXPORTS:
        value = getattr(import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'coordchart' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS, "__version__"})
