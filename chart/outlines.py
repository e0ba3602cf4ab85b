"""The chart obstacles as shapes: outlines through the certified interval ends, and polygons to draw.

Intervals in neighbouring columns that overlap are chained into one obstacle.
Where an obstacle forks (two intervals of one column overlap the same chain)
the second branch starts a chain of its own; where two chains meet one
interval, one of them ends there.
"""

from __future__ import annotations

import numpy as np

from .types import FloatArray

#: A chart interval as ``(s1, lo, hi)``.
Entry = tuple[float, float, float]
#: A chain of overlapping intervals, the interval of the column before that it forks from (or None) and
#: the interval of the column after that it merges into (or None).
Chain = tuple[list[Entry], Entry | None, Entry | None]


def outlines(s1: FloatArray, intervals: tuple[FloatArray, ...]) -> list[FloatArray]:
    """Closed outlines ``(s1, s2)``, one per chain: along the lower ends left to right, back along the upper ends.

    Parameters
    ----------
    s1 : ndarray, shape (K,)
        Column positions.
    intervals : tuple of ndarray, shape (m_k, 2)
        Each column's collision intervals of ``s2``.

    Returns
    -------
    list of ndarray, shape (m, 2)
    """
    return [_outline(np.asarray(chain)) for chain, _, _ in chains(s1, intervals)]


def regions(s1: FloatArray, intervals: tuple[FloatArray, ...]) -> list[FloatArray]:
    """Closed polygons ``(s1, s2)`` whose union is the drawn chart obstacles, one per chain.

    Each chain is joined to the interval it forks from or merges into in the
    neighbouring column, so branches meet without a gap, and a chain that
    starts or ends inside the chart is closed half a column beyond its last
    interval (where the sampled obstacle ends between two columns). The edges
    are straight between the certified interval ends of neighbouring columns.

    Parameters
    ----------
    s1, intervals
        As for :func:`outlines`.

    Returns
    -------
    list of ndarray, shape (m, 2)
    """
    half = 0.5 / max(len(s1) - 1, 1)
    drawn = []
    for chain, before, after in chains(s1, intervals):
        table = np.asarray(chain)
        first, last = table[:1].copy(), table[-1:].copy()
        first[0, 0], last[0, 0] = max(first[0, 0] - half, 0.0), min(last[0, 0] + half, 1.0)
        start = np.asarray([before]) if before is not None else first
        end = np.asarray([after]) if after is not None else last
        drawn.append(_outline(np.vstack([start, table, end])))
    return drawn


def chains(s1: FloatArray, intervals: tuple[FloatArray, ...]) -> list[Chain]:
    """The chains of overlapping intervals ``(s1, lo, hi)``, left to right, with their forks and merges."""
    found: list[list[Entry]] = []
    forks: list[Entry | None] = []
    merges: list[Entry | None] = []
    previous: list[tuple[int, Entry]] = []
    for position, column in zip(s1, intervals, strict=True):
        current: list[tuple[int, Entry]] = []
        for lo, hi in column:
            entry = (float(position), float(lo), float(hi))
            taken = {c for c, _ in current}
            touching = [(c, e) for c, e in previous if e[1] <= hi and e[2] >= lo]
            match = next((c for c, _ in touching if c not in taken), None)
            if match is None:
                found.append([])
                forks.append(touching[0][1] if touching else None)
                merges.append(None)
                match = len(found) - 1
            found[match].append(entry)
            current.append((match, entry))
        continued = {c for c, _ in current}
        for c, (_, a, b) in previous:
            if c not in continued:
                merges[c] = next((e for _, e in current if a <= e[2] and b >= e[1]), None)
        previous = current
    return list(zip(found, forks, merges, strict=True))


def _outline(table: FloatArray) -> FloatArray:
    """The closed outline (m, 2) of a chain of intervals ``(s1, lo, hi)`` (n, 3): lower ends out, upper ends back."""
    lower, upper = table[:, [0, 1]], table[::-1][:, [0, 2]]
    return np.vstack([lower, upper, lower[:1]])
