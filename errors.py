"""Exception hierarchy of coordchart, importable from every layer.

One root, :class:`CoordChartError`; each subclass also derives from the
matching built-in so that callers who only know ``ValueError`` still catch it.
"""

from __future__ import annotations


class CoordChartError(Exception):
    """Root of every error raised on purpose by coordchart."""


class ScenarioError(CoordChartError, ValueError):
    """The scenario is invalid: a key, a value, reach, limits or a collision.

    The message is one sentence naming the robot, the key and the value.
    """


class ScenarioWarning(UserWarning):
    """The scenario is valid but a value looks like a mistake (a heading in degrees)."""


class NoCoordinationError(CoordChartError, RuntimeError):
    """The scenario is valid but no monotone collision-free coordination exists."""


class OutputError(CoordChartError, ValueError):
    """An output cannot be written where it is asked for: a file where a folder must go, or no write access.

    Raised before any work is done and before anything is written; the message names the path.
    """


class PlanningError(CoordChartError, RuntimeError):
    """A planning stage failed to produce any verified schedule."""
