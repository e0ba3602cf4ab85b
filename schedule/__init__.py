"""coordchart's planning half: minimum-time coordination of two arms on their paths.

>>> from coordchart import schedule
>>> result = schedule.solve("scenario.toml")  # doctest: +SKIP
>>> result.duration, result.method  # doctest: +SKIP
"""

from coordchart.chart.errors import NoCoordinationError, PlanningError, ScenarioError
from coordchart.schedule.motion import CurveMotion, IndependentMotion, MonotoneCurve, QuadraticCurve, Trajectory
from coordchart.schedule.result import Candidate, Result
from coordchart.schedule.solve import solve
from coordchart.schedule.verify import Verification, verify_trajectory

__all__ = [
    "Candidate",
    "CurveMotion",
    "IndependentMotion",
    "MonotoneCurve",
    "NoCoordinationError",
    "PlanningError",
    "QuadraticCurve",
    "Result",
    "ScenarioError",
    "Trajectory",
    "Verification",
    "solve",
    "verify_trajectory",
]
