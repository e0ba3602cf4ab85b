"""coordchart's planning half: minimum-time coordination of two arms on their paths.

>>> from coordchart import schedule
>>> result = schedule.solve("scenario.toml")  # doctest: +SKIP
>>> result.duration, result.method  # doctest: +SKIP

The names below are loaded on first use, so that the command line's ``check``
and ``--help`` do not pay for the planner's imports.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

#: Public name -> the module (relative to this package) that defines it.
_EXPORTS = {
    "Candidate": ".model.candidate",
    "CurveMotion": ".model.motion",
    "IndependentMotion": ".model.motion",
    "MonotoneCurve": ".model.curves",
    "NoCoordinationError": "..errors",
    "PlanningError": "..errors",
    "QuadraticCurve": ".model.curves",
    "Result": ".report.result",
    "ScenarioError": "..errors",
    "Trajectory": ".model.trajectory",
    "Verification": ".model.verification",
    "solve": ".pipeline.solve",
    "verify_trajectory": ".checking.verify",
}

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

if TYPE_CHECKING:
    from ..errors import NoCoordinationError, PlanningError, ScenarioError
    from .checking.verify import verify_trajectory
    from .model.candidate import Candidate
    from .model.curves import MonotoneCurve, QuadraticCurve
    from .model.motion import CurveMotion, IndependentMotion
    from .model.trajectory import Trajectory
    from .model.verification import Verification
    from .pipeline.solve import solve
    from .report.result import Result


__getattr__ = lazy_exports(__name__, _EXPORTS)
