"""Timing: time-optimal laws along a path at the joints' limits, and provable lower bounds on their times.

:mod:`.passes` holds the TOPP-RA passes (controllable sets, greedy forward
pass), :mod:`.laws` the feasible time-optimal laws, :mod:`.law_bounds` the
relaxation that bounds every law from below, and :mod:`.arms` applies them to
one arm alone or to both along a coordination curve.
"""
