"""The ``coordchart`` command line (placeholder until the schedule package lands)."""

import sys


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    print("coordchart: not yet implemented", file=sys.stderr)
    return 1
