"""Jerk-limited re-timing of the chosen coordination (``jerk_limit`` in the scenario, ``--smooth``).

:mod:`.curve` smooths the chart curve (a quintic B-spline) and integrates
time laws along it, :mod:`.segment` times each rest-to-rest segment with a
jerk-limited NLP, :mod:`.plan` runs the steps, verifies and falls back.
"""
