"""coordchart's planning half: minimum-time coordination of two arms on their paths.

>>> from coordchart import schedule
>>> result = schedule.solve("scenario.toml")  # doctest: +SKIP
>>> result.duration, result.method  # doctest: +SKIP
"""

from ..errors import NoCoordinationError, PlanningError, ScenarioError
from .checking.verify import verify_trajectory
from .model.candidate import Candidate
from .model.curves import MonotoneCurve, QuadraticCurve
from .model.motion import CurveMotion, IndependentMotion
from .model.trajectory import Trajectory
from .model.verification import Verification
from .pipeline.solve import solve
from .report.result import Result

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
