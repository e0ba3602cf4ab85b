"""The export's sample grid: its allowed steps, its largest size and the decimals of its times.

Without numpy, so the command line can name the ranges in its help before anything heavy loads.
"""

from __future__ import annotations

from ...errors import ScenarioError

#: Decimal places of the sample times, s (far below any controller's clock, above float noise).
TIME_DECIMALS = 12
#: Sample steps of the exported trajectory allowed, s.
DT_RANGE = (1e-4, 0.05)
#: Most rows an exported trajectory may have.
MAX_ROWS = 2_000_000


def check_dt(dt: float, name: str = "dt") -> None:
    """Refuse a sample step outside :data:`DT_RANGE` with a sentence naming it as the caller spells it.

    Parameters
    ----------
    dt : float
        The sample step, s.
    name : str
        How the caller names it: ``"dt"`` in Python, ``"--dt"`` on the command line.

    Raises
    ------
    ScenarioError
    """
    low, high = DT_RANGE
    if not (isinstance(dt, (int, float)) and low <= dt <= high):
        raise ScenarioError(f"{name} must be between {low:g} and {high:g} s, got {dt!r}")
