"""Vectorized planar distance primitives used to build the chart.

All functions broadcast over leading dimensions: points have shape
``(..., 2)`` and every returned distance has shape ``(...)``, in the
scenario's length unit.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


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
    d1 = _cross(b - a, c - a)
    d2 = _cross(b - a, d - a)
    d3 = _cross(d - c, a - c)
    d4 = _cross(d - c, b - c)
    return (d1 * d2 < 0.0) & (d3 * d4 < 0.0)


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
    dist = np.minimum(
        np.minimum(point_segment_distance(a, c, d), point_segment_distance(b, c, d)),
        np.minimum(point_segment_distance(c, a, b), point_segment_distance(d, a, b)),
    )
    return np.where(segments_intersect(a, b, c, d), 0.0, dist)
