"""The record of an independent verification: clearance, limits, path, progress, and what failed."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Verification:
    """Outcome of :func:`verify_motion` or :func:`verify_trajectory` (or both, :meth:`joined`).

    Parameters
    ----------
    passed : bool
    failures : tuple of str
        One sentence per failed check.
    min_clearance : float
        Least distance between link surfaces found, length unit.
    velocity_ratio, acceleration_ratio : float
        Largest joint velocity / acceleration over its limit (exact values and finite differences).
    path_error : float
        Largest tip distance from the designated path point, length unit.
    """

    passed: bool
    failures: tuple[str, ...] = field(default_factory=tuple)
    min_clearance: float = float("nan")
    velocity_ratio: float = float("nan")
    acceleration_ratio: float = float("nan")
    path_error: float = float("nan")

    @classmethod
    def of(cls, failures: list[str], clearance: float, ratios: tuple[float, float], path_error: float):
        return cls(not failures, tuple(failures), clearance, ratios[0], ratios[1], path_error)

    def joined(self, other: Verification) -> Verification:
        """Both verifications as one: every failure, the worst figures."""
        failures = self.failures + other.failures
        return Verification(
            not failures,
            failures,
            min(self.min_clearance, other.min_clearance),
            max(self.velocity_ratio, other.velocity_ratio),
            max(self.acceleration_ratio, other.acceleration_ratio),
            max(self.path_error, other.path_error),
        )

    def as_dict(self) -> dict:
        """JSON-ready figures."""
        return {
            "passed": self.passed,
            "failures": list(self.failures),
            "min_clearance": self.min_clearance,
            "velocity_ratio": self.velocity_ratio,
            "acceleration_ratio": self.acceleration_ratio,
            "path_error": self.path_error,
        }
