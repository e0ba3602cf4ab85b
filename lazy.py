"""Packages that load their public names on first use.

``import coordchart.chart`` then costs only what the names asked for need: the
command line's ``check`` reads a scenario without importing the planner.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from importlib import import_module
from typing import Any


def lazy_exports(package: str, exports: dict[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``package`` that imports each name of ``exports`` when first asked for.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : dict of str to str
        Public name -> the module that defines it, relative to ``package`` (``".model.motion"``).

    Returns
    -------
    callable
        ``__getattr__(name)``; it stores each loaded name in the package, so it is looked up once.
    """

    def __getattr__(name: str) -> Any:
        if name in exports:
            value = getattr(import_module(exports[name], package), name)
            setattr(sys.modules[package], name, value)
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__
