"""coordchart's geometric half: arms, designated paths, virtual obstacles and the coordination chart.

numpy only; plotting lives in :mod:`coordchart.chart.plot` and imports matplotlib lazily. The names
below are loaded on first use, so that reading a scenario does not import the chart's machinery.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

#: Public name -> the module (relative to this package) that defines it.
_EXPORTS = {
    "Arm": ".arm",
    "CartesianPath": ".paths",
    "Connectivity": ".coordination",
    "CoordChartError": "..errors",
    "CoordinationChart": ".coordination",
    "JointPath": ".paths",
    "NoCoordinationError": "..errors",
    "Obstacle": ".virtual",
    "PlanningError": "..errors",
    "PointVirtualObstacle": ".virtual",
    "Scenario": ".scenario",
    "ScenarioError": "..errors",
    "ScenarioWarning": "..errors",
    "VirtualObstacle": ".virtual",
    "arc_path": ".paths",
    "build_chart": ".coordination",
    "bundled_scenario_path": ".scenario",
    "bundled_scenarios": ".scenario",
    "default_scenario_path": ".scenario",
    "disc_obstacle": ".virtual",
    "line_path": ".paths",
    "links_obstacle": ".virtual",
    "load_scenario": ".scenario",
    "monotone_reachable": ".coordination",
    "parse_scenario": ".scenario",
    "point_case": ".virtual",
    "point_obstacle": ".virtual",
    "point_virtual_obstacle": ".virtual",
    "polygon_obstacle": ".virtual",
    "polyline_path": ".paths",
    "segment_obstacle": ".virtual",
}

__all__ = [
    "Arm",
    "CartesianPath",
    "Connectivity",
    "CoordChartError",
    "CoordinationChart",
    "JointPath",
    "NoCoordinationError",
    "Obstacle",
    "PlanningError",
    "PointVirtualObstacle",
    "Scenario",
    "ScenarioError",
    "ScenarioWarning",
    "VirtualObstacle",
    "arc_path",
    "build_chart",
    "bundled_scenario_path",
    "bundled_scenarios",
    "default_scenario_path",
    "disc_obstacle",
    "line_path",
    "links_obstacle",
    "load_scenario",
    "monotone_reachable",
    "parse_scenario",
    "point_case",
    "point_obstacle",
    "point_virtual_obstacle",
    "polygon_obstacle",
    "polyline_path",
    "segment_obstacle",
]

if TYPE_CHECKING:
    from ..errors import CoordChartError, NoCoordinationError, PlanningError, ScenarioError, ScenarioWarning
    from .arm import Arm
    from .coordination import Connectivity, CoordinationChart, build_chart, monotone_reachable
    from .paths import CartesianPath, JointPath, arc_path, line_path, polyline_path
    from .scenario import (
        Scenario,
        bundled_scenario_path,
        bundled_scenarios,
        default_scenario_path,
        load_scenario,
        parse_scenario,
    )
    from .virtual import (
        Obstacle,
        PointVirtualObstacle,
        VirtualObstacle,
        disc_obstacle,
        links_obstacle,
        point_case,
        point_obstacle,
        point_virtual_obstacle,
        polygon_obstacle,
        segment_obstacle,
    )


__getattr__ = lazy_exports(__name__, _EXPORTS)
