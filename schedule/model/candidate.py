"""A complete schedule that passed verification, with how it was made."""

from __future__ import annotations

from dataclasses import dataclass, field

from .motion import Motion
from .trajectory import Trajectory
from .verification import Verification


@dataclass(frozen=True)
class Candidate:
    """A complete schedule that passed verification.

    Parameters
    ----------
    name : str
        How it was made (``"min_delay_robot1_first"``, ``"search route 1"``, ``"nlp from ..."``).
    duration : float
        Duration of its sampled trajectory, s.
    trajectory : Trajectory
    verification : Verification
    motion : Motion
        The continuous coordination the samples were taken from.
    planned_duration : float
        Duration of the plan before it was stretched onto whole sample steps, s.
    """

    name: str
    duration: float
    trajectory: Trajectory
    verification: Verification
    motion: Motion = field(repr=False)
    planned_duration: float = float("nan")
