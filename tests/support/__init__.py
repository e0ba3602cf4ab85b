"""Helpers shared by the tests: scenario factories and the independent trajectory check."""
