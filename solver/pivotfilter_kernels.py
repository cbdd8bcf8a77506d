"""Numba kernel: scipy.signal.sosfiltfilt's zero-phase filtering, for the pivot reaction."""

from __future__ import annotations

import numba
import numpy as np


# Not fastmath: the products and sums are scipy's, in its order, without fused multiply-adds.
@numba.njit(cache=True, nogil=True)
def sosfiltfilt(sos: np.ndarray, zi: np.ndarray, x: np.ndarray, edge: int) -> np.ndarray:
    """scipy.signal.sosfiltfilt(sos, x) with odd padding of edge samples (0 < edge < len x);
    zi: scipy.signal.sosfilt_zi(sos). Returns the filtered signal (len x)."""
    n = x.shape[0]
    ext = np.empty(n + 2 * edge)
    for i in range(edge):
        ext[i] = 2.0 * x[0] - x[edge - i]
        ext[n + edge + i] = 2.0 * x[n - 1] - x[n - 2 - i]
    ext[edge:edge + n] = x
    _sosfilt(sos, zi, ext[0], ext, 1)
    _sosfilt(sos, zi, ext[ext.shape[0] - 1], ext, -1)
    return ext[edge:edge + n].copy()


@numba.njit(cache=True, nogil=True)
def sosfiltfilt_peak(sos: np.ndarray, zi: np.ndarray, x: np.ndarray,
                     edge: int) -> tuple[np.ndarray, float]:
    """(sosfiltfilt(sos, zi, x, edge), the largest |value| of it; NaN if one is, as np.max
    gives it): the filtered signal and its peak in one call."""
    y = sosfiltfilt(sos, zi, x, edge)
    peak = 0.0
    for i in range(y.shape[0]):
        a = abs(y[i])
        if (a > peak or a != a) and peak == peak:  # a NaN, once seen, stays
            peak = a
    return y, peak


@numba.njit(cache=True, nogil=True)
def _sosfilt(sos: np.ndarray, zi: np.ndarray, x0: float, y: np.ndarray, direction: int) -> None:
    """Filter y in place, forward (direction 1) or backward (-1), from the state zi x0:
    scipy's direct form II transposed, section after section at each sample."""
    ns = sos.shape[0]
    z = np.empty((ns, 2))
    for s in range(ns):
        z[s, 0] = zi[s, 0] * x0
        z[s, 1] = zi[s, 1] * x0
    n = y.shape[0]
    for m in range(n):
        i = m if direction > 0 else n - 1 - m
        x_cur = y[i]
        for s in range(ns):
            x_new = sos[s, 0] * x_cur + z[s, 0]
            z[s, 0] = sos[s, 1] * x_cur - sos[s, 4] * x_new + z[s, 1]
            z[s, 1] = sos[s, 2] * x_cur - sos[s, 5] * x_new
            x_cur = x_new
        y[i] = x_cur
