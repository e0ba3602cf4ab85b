"""``python -m coordchart``: the ``coordchart`` command line."""

from coordchart.schedule.cli import main

raise SystemExit(main())
