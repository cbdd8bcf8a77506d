"""Numba kernel: the range of the bat angle over a chunk, for the switch terminal's quick
look (two numpy reductions over a 50-row column cost more than the switches' own logic)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def value_range(rows: np.ndarray, col: int) -> tuple[float, float]:
    """(min, max) of rows[:, col] (n >= 1 rows), or (nan, nan) if it holds a NaN (as numpy's
    min and max)."""
    lo = hi = rows[0, col]
    for i in range(rows.shape[0]):
        v = rows[i, col]
        if math.isnan(v):
            return math.nan, math.nan
        if v < lo:
            lo = v
        elif v > hi:
            hi = v
    return lo, hi
