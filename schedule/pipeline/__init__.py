"""The planning pipeline: chart, baselines, route search, NLPs, time laws, verification, the choice."""
