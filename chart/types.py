"""The array types of the whole project, in one place (shapes and units live in each docstring)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Real arrays: positions, angles, times, rates.
FloatArray = NDArray[np.float64]
#: Masks: chart rasters, blocked cells.
BoolArray = NDArray[np.bool_]
#: Indices and labels.
IntArray = NDArray[np.intp]

__all__ = ["ArrayLike", "BoolArray", "FloatArray", "IntArray"]
