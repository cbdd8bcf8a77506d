"""Numba kernel: the contact pulse's width above a fraction of its peak, in one pass.

The same arithmetic as the numpy it replaced (max, the first and last samples at or above
the level, and np.interp's slope, product and sum at each edge; no fast-math, so no fused
multiply-adds), in one call instead of five array operations: right after the FE run each
numpy call costs tens of microseconds with the caches cold.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def crossing(level: float, f_below: float, f_at: float, t_below: float, t_at: float) -> float:
    """Time (s) where the force, linear from f_below < level at t_below to f_at >= level at
    t_at, reaches level: np.interp(level, [f_below, f_at], [t_below, t_at])'s arithmetic."""
    if level == f_at:
        return t_at
    return (t_at - t_below) / (f_at - f_below) * (level - f_below) + t_below


@numba.njit(cache=True, nogil=True)
def pulse_width(t_s: np.ndarray, force_N: np.ndarray, fraction: float) -> float:  # noqa: N803
    """Time (s) from the first up- to the last down-crossing of fraction * peak force,
    interpolated; 0 for fewer than two samples or no positive force (NaN-free samples)."""
    n = force_N.shape[0]
    if n < 2:
        return 0.0
    peak = force_N[0]
    for k in range(1, n):
        if force_N[k] > peak:
            peak = force_N[k]
    if not peak > 0.0:
        return 0.0
    level = fraction * peak
    i = 0
    while force_N[i] < level:
        i += 1
    j = n - 1
    while force_N[j] < level:
        j -= 1
    t_up, t_down = t_s[i], t_s[j]
    if i > 0:
        t_up = crossing(level, force_N[i - 1], force_N[i], t_s[i - 1], t_up)
    if j < n - 1:
        # Read the falling edge backwards, so that the force rises along it too.
        t_down = crossing(level, force_N[j + 1], force_N[j], t_s[j + 1], t_down)
    return t_down - t_up
