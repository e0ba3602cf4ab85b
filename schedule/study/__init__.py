"""Cell studies: many solves of one scenario with some keys varied, locally or on a cluster.

:mod:`.spec` reads a study file into its cases, :mod:`.runner` solves them on
any :class:`concurrent.futures.Executor`, :mod:`.store` keeps each finished
case and writes the table, :mod:`.figures` draws it and :mod:`.command` is
``coordchart study``.
"""

from .figures import dimensions, draw_line, write_figures
from .runner import run_study, solve_case
from .spec import Study, StudyError, load_study, parse_study
from .store import StudyResult, read_csv

__all__ = [
    "Study",
    "StudyError",
    "StudyResult",
    "dimensions",
    "draw_line",
    "load_study",
    "parse_study",
    "read_csv",
    "run_study",
    "solve_case",
    "write_figures",
]
