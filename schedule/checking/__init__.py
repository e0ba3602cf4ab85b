"""Checking: independent verification of schedules, and the acceptance rule of a returned schedule.

Nothing here plans; the verifier re-derives the geometry from the scenario contract.
"""
