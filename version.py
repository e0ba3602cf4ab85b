"""The installed coordchart's version, read from the distribution's metadata when first asked for."""

from __future__ import annotations

from functools import cache


@cache
def coordchart_version() -> str:
    """The installed distribution's version (summary.json, the key of a study's stored cases, ``--version``).

    ``importlib.metadata`` costs start-up, so it is imported only when asked.
    """
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("coordchart")
    except PackageNotFoundError:  # pragma: no cover - a source tree without an install
        return "unknown"
