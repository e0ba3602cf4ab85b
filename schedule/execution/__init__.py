"""Execution in a real cell: timing margin, position-based handshakes, replay under faults, handshake plans.

A timed schedule is safe only while both arms run on time:

- :func:`.margin.timing_margin`: how late or early each arm may run,
  independently, before the cell loses its clearance;
- :func:`.handshakes.handshakes`: wait conditions on positions ("robot 2 does
  not pass ``s2 = b`` until robot 1 has reached ``s1 >= a``") that make every
  monotone execution respecting them collision-free, whatever the timing;
- :func:`.replay.replay`: a simulator of the arms under injected faults (late
  start, pauses, an arm slowed), timed or with handshakes;
- :func:`.plan.handshake_plan`: the plan to run with handshakes, which on time
  never waits for one; :func:`.practice.practice`: the interlock of industrial practice.
"""

from .handshakes import Handshake, handshakes, handshakes_json
from .margin import timing_margin
from .plan import HandshakePlan, handshake_plan
from .practice import practice
from .replay import Faults, Replay, replay

__all__ = [
    "Faults",
    "Handshake",
    "HandshakePlan",
    "Replay",
    "handshake_plan",
    "handshakes",
    "handshakes_json",
    "practice",
    "replay",
    "timing_margin",
]
