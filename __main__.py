"""``python -m coordchart``: the command line."""

from .schedule.cli import command

if __name__ == "__main__":
    command()
