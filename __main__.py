"""``python -m coordchart``: the ``coordchart`` command line."""

from .schedule.cli.main import main

raise SystemExit(main())
