"""Industrial practice for comparison: an interlock zone run with its single handshake."""

from __future__ import annotations

import numpy as np

from ...chart.coordination import CoordinationChart
from ...chart.scenario import Scenario
from ..model.motion import IndependentMotion, Motion
from ..timing.arms import arm_profiles
from .handshakes import Handshake, interlock_handshakes
from .replay import Faults, replay


def practice(scenario: Scenario, chart: CoordinationChart) -> tuple[Motion, list[Handshake]]:
    """Today's practice: each arm on its own time-optimal law, one interlock handshake, the faster leader on time.

    Unlike the interlock baseline's plan, the waiting arm has no timed rest:
    it stops at its zone's entry only while the other arm has not left its own.
    """
    laws = arm_profiles(scenario).laws
    motion = IndependentMotion(laws)
    options = [interlock_handshakes(chart, motion, first) for first in (0, 1)]
    times = [replay(scenario, motion, Faults.none(), rule).cycle_time[0] for rule in options]
    return motion, options[int(np.argmin(times))]
