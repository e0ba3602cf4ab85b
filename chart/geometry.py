"""Vectorized planar distance primitives used to build the chart.

All functions broadcast over leading dimensions: points have shape
``(..., 2)`` and every returned distance has shape ``(...)``, in the
scenario's length unit.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .types import FloatArray


def point_segment_distance(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Distance from points ``p`` to segments ``[a, b]``.

    Parameters
    ----------
    p, a, b : ndarray, shape (..., 2)
        Query points and segment end points (broadcast together).

    Returns
    -------
    ndarray, shape (...)
        Euclidean distance.
    """
    return _point_to_segment(
        (p[..., 0] - a[..., 0], p[..., 1] - a[..., 1]), (b[..., 0] - a[..., 0], b[..., 1] - a[..., 1])
    )


def segments_intersect(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> NDArray[np.bool_]:
    """Whether segments ``[a, b]`` and ``[c, d]`` cross (proper crossings).

    Touching and collinear overlaps are not reported here: they have distance
    zero at an end point, which :func:`segment_segment_distance` finds anyway.

    Parameters
    ----------
    a, b, c, d : ndarray, shape (..., 2)

    Returns
    -------
    ndarray of bool, shape (...)
    """
    d1, d2, d3, d4 = _orientations(_differences(a, b, c, d))
    return _opposite(d1, d2) & _opposite(d3, d4)


#: An ``(x, y)`` pair of component arrays.
Components = tuple[FloatArray, FloatArray]


def _opposite(u: FloatArray, v: FloatArray) -> NDArray[np.bool_]:
    """Where ``u`` and ``v`` have opposite signs, neither zero (by their signs: their product may underflow)."""
    return np.sign(u) * np.sign(v) < 0.0


def _differences(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> tuple[Components, ...]:
    """``b - a``, ``d - c``, ``c - a``, ``d - a``, ``a - c``, ``b - c`` by components, each taken once for the
    distances and the orientations alike."""
    (ax, ay), (bx, by), (cx, cy), (dx, dy) = ((p[..., 0], p[..., 1]) for p in (a, b, c, d))
    ab, cd = (bx - ax, by - ay), (dx - cx, dy - cy)
    return ab, cd, (cx - ax, cy - ay), (dx - ax, dy - ay), (ax - cx, ay - cy), (bx - cx, by - cy)


def _orientations(differences: tuple[Components, ...]) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Twice the signed areas of (a, b, c), (a, b, d), (c, d, a), (c, d, b), each shape (...), from
    :func:`_differences`."""
    ab, cd, ca, da, ac, bc = differences
    return (
        ab[0] * ca[1] - ab[1] * ca[0],
        ab[0] * da[1] - ab[1] * da[0],
        cd[0] * ac[1] - cd[1] * ac[0],
        cd[0] * bc[1] - cd[1] * bc[0],
    )


def segment_segment_distance(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> FloatArray:
    """Least distance between segments ``[a, b]`` and ``[c, d]`` in the plane.

    In 2D the least distance of two disjoint segments is attained at an end
    point of one of them, so it is the least of four point-segment distances,
    or zero where the segments cross.

    Parameters
    ----------
    a, b, c, d : ndarray, shape (..., 2)

    Returns
    -------
    ndarray, shape (...)
    """
    return np.maximum(signed_segment_distance(a, b, c, d), 0.0)


def signed_segment_distance(a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray) -> FloatArray:
    """Signed separation of segments ``[a, b]`` and ``[c, d]``: negative where they cross.

    Where the segments are disjoint it is their least distance; where they
    cross it is minus the penetration depth, the shortest translation that
    separates them: the least distance of an end point to the other
    segment's line (the depth of the origin in the parallelogram
    ``[a, b] - [c, d]``, whose edges are parallel to the two segments). Both
    branches meet at 0 when an end point touches the other segment, so the
    value is continuous, and it changes no faster than the segments' points
    move: a crossing is a sign change, which bisection can bracket, rather
    than a range where the distance stays 0.

    Parameters
    ----------
    a, b, c, d : ndarray, shape (..., 2)
        Segment end points, length unit (broadcast together).

    Returns
    -------
    ndarray, shape (...)
        Length unit.
    """
    differences = _differences(a, b, c, d)
    ab, cd, ca, da, ac, bc = differences
    dist = np.minimum(
        np.minimum(_point_to_segment(ac, cd), _point_to_segment(bc, cd)),
        np.minimum(_point_to_segment(ca, ab), _point_to_segment(da, ab)),
    )
    d1, d2, d3, d4 = _orientations(differences)
    crossing = _opposite(d1, d2) & _opposite(d3, d4)
    if not np.any(crossing):
        return dist
    # A proper crossing implies both segments have positive length, so the divisions are safe there.
    len_ab = np.where(crossing, np.hypot(*ab), 1.0)
    len_cd = np.where(crossing, np.hypot(*cd), 1.0)
    depth = np.minimum(np.minimum(np.abs(d1), np.abs(d2)) / len_ab, np.minimum(np.abs(d3), np.abs(d4)) / len_cd)
    return np.where(crossing, -depth, dist)


def _point_to_segment(offset: Components, along: Components) -> FloatArray:
    """:func:`point_segment_distance` from the point's offset from the segment's start and the segment's
    direction (its end minus its start), each as ``(x, y)`` components."""
    (apx, apy), (abx, aby) = offset, along
    denom = abx * abx + aby * aby
    t = np.clip((apx * abx + apy * aby) / np.where(denom > 0.0, denom, 1.0), 0.0, 1.0)
    return np.hypot(apx - t * abx, apy - t * aby)
