"""The fastest verified schedules known for the bundled scenarios, to reach and beat.

Source: the project's ``BEST_KNOWN.md`` (shared with the developers, 2026-12):
each duration is a schedule exported as a trajectory and checked
independently (exact link geometry every 0.1 ms, finite differences of every
joint at most 1.0000 of its limit). The per-arm optima are TOPPRA's durations
as its grid is refined (2,000 and 4,000 points per piece, extrapolated).
A lower bound above any of these durations is wrong.
"""

from __future__ import annotations

#: Scenario -> (best known duration, s; how it was found).
BEST_KNOWN: dict[str, tuple[float, str]] = {
    "corridor": (1.2453, "time-domain NLP, a time law per arm, 700 intervals"),
    "swap_a": (1.5475, "minimum delay (planned, before the 1 ms grid)"),
    "swap_b": (1.5694, "minimum delay (planned)"),
    "swap_c": (1.5701, "minimum delay (planned)"),
    "transit_a": (1.1066, "minimum delay (planned)"),
    "transit_b": (0.9818, "minimum delay (planned)"),
    "transit_c": (1.0593, "minimum delay (planned)"),
}
#: Scenario -> each arm's converged time-optimal duration alone, s.
ARM_OPTIMA: dict[str, tuple[float, float]] = {
    "corridor": (1.1327, 0.7762),
    "swap_a": (1.1192, 1.0862),
    "swap_b": (0.9694, 1.2648),
    "swap_c": (1.2099, 1.0643),
    "transit_a": (1.0344, 0.8370),
    "transit_b": (0.8839, 0.9555),
    "transit_c": (0.7857, 0.8392),
}
