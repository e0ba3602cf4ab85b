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

#: Public name -> the module that defines it.
_EXPORTS = {
    "load_scenario": "coordchart.chart.scenario",
    "parse_scenario": "coordchart.chart.scenario",
    "bundled_scenario_path": "coordchart.chart.scenario",
    "bundled_scenarios": "coordchart.chart.scenario",
    "Scenario": "coordchart.chart.scenario",
    "CoordChartError": "coordchart.chart.errors",
    "ScenarioError": "coordchart.chart.errors",
    "ScenarioWarning": "coordchart.chart.errors",
    "NoCoordinationError": "coordchart.chart.errors",
    "PlanningError": "coordchart.chart.errors",
    "solve": "coordchart.schedule.solve",
    "Result": "coordchart.schedule.result",
}

__all__ = [
    "CoordChartError",
    "NoCoordinationError",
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

    from coordchart.chart.errors import (
        CoordChartError,
        NoCoordinationError,
        PlanningError,
        ScenarioError,
        ScenarioWarning,
    )
    from coordchart.chart.scenario import (
        Scenario,
        bundled_scenario_path,
        bundled_scenarios,
        load_scenario,
        parse_scenario,
    )
    from coordchart.schedule.result import Result
    from coordchart.schedule.solve import solve


def _installed_version() -> str:
    """The installed distribution's version (importlib.metadata costs start-up, so only when asked)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("coordchart")
    except PackageNotFoundError:  # pragma: no cover - a source tree without an install
        return "unknown"


def __getattr__(name: str) -> Any:
    if name == "__version__":
        globals()[name] = _installed_version()
        return globals()[name]
    if name in _EXPORTS:
        value = getattr(import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'coordchart' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
