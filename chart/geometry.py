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
    abx, aby = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    apx, apy = p[..., 0] - a[..., 0], p[..., 1] - a[..., 1]
    denom = abx * abx + aby * aby
    t = np.clip((apx * abx + apy * aby) / np.where(denom > 0.0, denom, 1.0), 0.0, 1.0)
    return np.hypot(apx - t * abx, apy - t * aby)


def _cross(u: FloatArray, v: FloatArray) -> FloatArray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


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
    d1, d2, d3, d4 = _orientations(a, b, c, d)
    return (d1 * d2 < 0.0) & (d3 * d4 < 0.0)


def _orientations(
    a: FloatArray, b: FloatArray, c: FloatArray, d: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Twice the signed areas of (a, b, c), (a, b, d), (c, d, a), (c, d, b), each shape (...)."""
    return _cross(b - a, c - a), _cross(b - a, d - a), _cross(d - c, a - c), _cross(d - c, b - c)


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
    dist = np.minimum(
        np.minimum(point_segment_distance(a, c, d), point_segment_distance(b, c, d)),
        np.minimum(point_segment_distance(c, a, b), point_segment_distance(d, a, b)),
    )
    d1, d2, d3, d4 = _orientations(a, b, c, d)
    crossing = (d1 * d2 < 0.0) & (d3 * d4 < 0.0)
    if not np.any(crossing):
        return dist
    # A proper crossing implies both segments have positive length, so the divisions are safe there.
    len_ab = np.where(crossing, np.hypot(b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]), 1.0)
    len_cd = np.where(crossing, np.hypot(d[..., 0] - c[..., 0], d[..., 1] - c[..., 1]), 1.0)
    depth = np.minimum(np.minimum(np.abs(d1), np.abs(d2)) / len_ab, np.minimum(np.abs(d3), np.abs(d4)) / len_cd)
    return np.where(crossing, -depth, dist)
