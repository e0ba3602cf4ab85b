"""Execution in a real cell: timing margin, position-based handshakes, replay under faults, handshake plans.

A timed schedule is safe only while both arms run on time:

- :func:`.margin.timing_margin`: how late or early each arm may run,
  independently, before the cell loses its clearance;
- :func:`.handshakes.handshakes`: wait conditions on positions ("robot 2 does
  not pass ``s2 = b`` until robot 1 has reached ``s1 >= a``") that make every
  monotone execution respecting them collision-free, whatever the timing;
  :func:`.handshakes.delay_handshakes` those of a cell of N arms, whose
  wait-for graph (:func:`.handshakes.wait_for_cycle`) has no cycle;
- :func:`.replay.replay`: a simulator of the arms (two, or a cell's N) under injected faults (late
  start, pauses, an arm slowed), timed or with handshakes;
- :func:`.plan.handshake_plan`: the plan to run with handshakes, which on time
  never waits for one; :func:`.practice.practice`: the interlock of industrial practice.
"""

from .handshakes import Handshake, delay_handshakes, handshakes, handshakes_json, wait_for_cycle
from .margin import timing_margin
from .plan import HandshakePlan, handshake_plan
from .practice import practice
from .replay import Faults, Replay, replay

__all__ = [
    "Faults",
    "Handshake",
    "HandshakePlan",
    "Replay",
    "delay_handshakes",
    "handshake_plan",
    "handshakes",
    "handshakes_json",
    "practice",
    "replay",
    "timing_margin",
    "wait_for_cycle",
]
