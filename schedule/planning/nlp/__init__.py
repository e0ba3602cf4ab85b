"""The CasADi NLPs: minimum-time monotone coordinations that avoid the chart obstacles.

Two formulations, run in turn by :func:`coordchart.schedule.pipeline.solve.solve`:
the path-rate NLP (:mod:`.path_rate`, one curve and one time law along it)
moves a whole route quickly; the time-domain NLP (:mod:`.time_domain`, a time
law per arm) refines the fastest schedule found. Neither's own duration is
exported: each curve is timed exactly and verified on the exact geometry.
"""
