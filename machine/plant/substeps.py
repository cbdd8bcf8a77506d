"""The plant's sub-step grid: end times of the sub-steps of one advance."""

from __future__ import annotations

import functools

import numpy as np


@functools.cache
def step_offsets(n: int, dt_ns: int) -> np.ndarray:
    """dt_ns * (1, 2, ..., n) (int64, read only): the end times of n sub-steps after an
    advance's start. The plant asks for the same one or two every millisecond."""
    out = dt_ns * np.arange(1, n + 1, dtype=np.int64)
    out.flags.writeable = False
    return out
