"""The ``coordchart`` command line: ``check``, ``chart``, ``solve``, ``replay`` and ``study``."""

from __future__ import annotations

import os
import sys
from typing import NoReturn

#: Commands whose process ends as soon as they return (:func:`command`); a study ends the usual way, its worker
#: pool's own clean-up included.
QUICK_EXIT = frozenset({"check", "chart", "solve", "replay"})


def command() -> NoReturn:
    """The ``coordchart`` executable: :func:`~coordchart.schedule.cli.main.main`, then the process ends.

    When ``main`` returns, every output is committed and every child process
    has ended: the interpreter's own clean-up, which frees every module and
    array one by one (about 50 ms after a solve), would only delay the exit.
    So after :data:`QUICK_EXIT` commands the streams are flushed and the
    process ends at once, with the command's exit status.
    """
    from .main import main

    status = main()
    if not QUICK_EXIT.intersection(sys.argv[1:2]):
        sys.exit(status)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: what it would not take is lost either way
            pass
    os._exit(status)
