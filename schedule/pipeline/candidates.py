"""The pool of candidate schedules: each verified as it is offered, the fastest kept, why others failed recorded."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from ...chart.scenario import Scenario
from ...errors import PlanningError, ScenarioError
from ..checking.acceptance import realize, short_of_standoff
from ..model.candidate import Candidate
from ..model.motion import Motion
from ..model.provenance import Provenance
from ..model.sampling import MAX_ROWS


@dataclass
class Stages:
    """Wall time per pipeline stage, s, and who is told when a new stage begins.

    Parameters
    ----------
    announce : callable or None
        Called with a stage's name each time the pipeline moves on to another stage.
    """

    announce: Callable[[str], None] | None = None
    seconds: dict[str, float] = field(default_factory=dict)
    current: str = ""

    def timed(self, stage: str, work: Callable):
        """``work()``, its wall time booked to ``stage``."""
        if stage != self.current:
            self.current = stage
            if self.announce is not None:
                self.announce(stage)
        started = time.perf_counter()
        try:
            return work()
        finally:
            self.seconds[stage] = self.seconds.get(stage, 0.0) + time.perf_counter() - started


@dataclass
class CandidatePool:
    """Every schedule tried: the verified ones and why the others were not.

    Parameters
    ----------
    scenario : Scenario
    dt : float
        Sample step of the exported trajectories, s.
    stages : Stages
        Where verification time is booked.
    """

    scenario: Scenario
    dt: float
    stages: Stages
    accepted: list[Candidate] = field(default_factory=list)
    rejected: dict[str, str] = field(default_factory=dict)

    def reject(self, made: Provenance, reason: str) -> None:
        """Record why the schedule ``made`` gives no candidate."""
        self.rejected[made.label] = reason

    def consider(
        self, made: Provenance, motion: Motion | None, reason: str = "the rule gives no collision-free schedule"
    ) -> bool:
        """Verify a motion and keep it if it passes; ``None`` records ``reason``. Whether it verified."""
        if motion is None:
            self.reject(made, reason)
            return False
        if motion.duration / self.dt > MAX_ROWS:
            raise ScenarioError(
                f"the motion takes {motion.duration:.6g} s, so --dt {self.dt:g} would export more than {MAX_ROWS} "
                "rows: choose a larger --dt"
            )
        candidate = self.stages.timed("verification", lambda: realize(self.scenario, made, motion, self.dt))
        if isinstance(candidate, str):
            self.reject(made, candidate)
            return False
        shortfall = short_of_standoff(self.scenario, candidate.verification)
        if shortfall is not None:
            self.reject(made, shortfall)
            return False
        self.accepted.append(candidate)
        # A searched route is recorded rejected while it seems too slow to time; once timed it is judged anew.
        self.rejected.pop(made.label, None)
        return True

    @property
    def best(self) -> Candidate | None:
        """The fastest verified candidate, by its planned duration.

        Exported durations are the planned ones rounded up to whole steps, so
        the choice is the same at every ``dt`` (ties at a coarse step do not
        flip it) and the fastest plan is also the fastest export.
        """
        return min(self.accepted, key=lambda c: c.planned_duration, default=None)


def attempt(stages: Stages, stage: str, make: Callable[[], Motion | None]) -> Motion | None:
    """``make()`` timed as ``stage``; ``None`` where planning fails (the rule gives no motion here)."""
    try:
        return stages.timed(stage, make)
    except PlanningError:
        return None
