"""``python -m coordchart``: the command line."""

import sys

from .schedule.cli.main import main

if __name__ == "__main__":
    sys.exit(main())
