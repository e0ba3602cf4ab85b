"""coordchart's geometric half: arms, designated paths, virtual obstacles and the coordination chart.

numpy only; plotting lives in :mod:`coordchart.chart.plot` and imports matplotlib lazily.
"""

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
