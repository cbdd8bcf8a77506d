"""Numba kernel: the range of the bat angle over a chunk, for the switch terminal's quick
look (two numpy reductions over a 50-row column cost more than the switches' own logic),
and its last value."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def value_range(rows: np.ndarray, col: int) -> tuple[float, float, float]:
    """(min, max) of rows[:, col] (n >= 1 rows), or (nan, nan) if it holds a NaN (as numpy's
    min and max), and its last value (the terminal keeps it for the next chunk)."""
    last = rows[rows.shape[0] - 1, col]
    lo = hi = rows[0, col]
    for i in range(rows.shape[0]):
        v = rows[i, col]
        if math.isnan(v):
            return math.nan, math.nan, last
        if v < lo:
            lo = v
        elif v > hi:
            hi = v
    return lo, hi, last
