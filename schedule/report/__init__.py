"""The result of a solve and its presentations: summary.json, output files, figures and the animation."""
