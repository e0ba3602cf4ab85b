"""The planning pipeline: chart, baselines, route search, NLPs, time laws, verification, the choice."""

#: The planning efforts :func:`~coordchart.schedule.pipeline.solve.solve` takes (here, so that the command line
#: names them without importing the pipeline).
EFFORTS = ("default", "max")
