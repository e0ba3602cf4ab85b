"""coordchart's planning half: minimum-time coordination of two arms on their paths."""
