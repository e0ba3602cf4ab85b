"""A complete schedule that passed verification, with how it was made."""

from __future__ import annotations

from dataclasses import dataclass, field

from .motion import Motion
from .provenance import Provenance
from .trajectory import Trajectory
from .verification import Verification


@dataclass(frozen=True)
class Candidate:
    """A complete schedule that passed verification.

    Parameters
    ----------
    provenance : Provenance
        How it was made: the planning steps, first to last.
    duration : float
        Duration of its sampled trajectory, s.
    trajectory : Trajectory
    verification : Verification
    motion : Motion
        The continuous coordination the samples were taken from.
    planned_duration : float
        Duration of the plan before it was stretched onto whole sample steps, s.
    """

    provenance: Provenance
    duration: float
    trajectory: Trajectory
    verification: Verification
    motion: Motion = field(repr=False)
    planned_duration: float = float("nan")

    @property
    def name(self) -> str:
        """The unique label of how it was made (:attr:`Provenance.label`), e.g. ``"min_delay_robot1_first"``."""
        return self.provenance.label

    @property
    def method(self) -> str:
        """The short name of the last step that made it (:attr:`Provenance.method`), e.g. ``"time-domain NLP"``."""
        return self.provenance.method
