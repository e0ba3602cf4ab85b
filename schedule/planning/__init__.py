"""Planning: baselines, the route search, the chart lower bound, the two NLPs and the jerk-limited re-timing.

Each part returns motions; verification and the choice among them are the pipeline's.
"""
