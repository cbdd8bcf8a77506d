"""The pivot reaction low-passed as a load cell's conditioning would show it.

A 2nd-order Butterworth run forward and backward (scipy.signal.sosfiltfilt: zero phase, so
the filtered peak is not delayed, and the magnitude response is squared, -6 dB at the
cut-off). The reaction's samples are not uniform (the FE ball's steps, then the response
tail), so it is first interpolated onto a uniform grid of the tail's spacing. The
forward-backward pass is one numba kernel doing scipy's arithmetic in scipy's order (its
result is scipy's to the bit, a test holds it): scipy's own call spends ~0.3 ms an impact
in Python around ~20 us of filtering.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numba
import numpy as np

from .errors import ModelError

DEFAULT_CUTOFF_HZ = 300.0
ORDER = 2


def check_cutoff(cutoff_hz: float, sample_s: float) -> None:
    """One clear line for a cut-off the grid cannot carry (0 < f_c < Nyquist)."""
    nyquist = 0.5 / sample_s
    if not (isinstance(cutoff_hz, int | float) and math.isfinite(cutoff_hz)
            and 0.0 < cutoff_hz < nyquist):
        raise ModelError(f"reaction cut-off {cutoff_hz!r} Hz is not allowed: use a frequency "
                         f"above 0 and below {nyquist:g} Hz (half the {sample_s * 1e6:g} us "
                         "sampling)")


def lowpass(t_s: np.ndarray, signal: np.ndarray, cutoff_hz: float,
            sample_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(uniform times s, zero-phase Butterworth-filtered signal) of a sampled history."""
    check_cutoff(cutoff_hz, sample_s)
    grid = np.arange(t_s[0], t_s[-1] + 0.5 * sample_s, sample_s)
    uniform = np.interp(grid, t_s, signal)
    sos, zi = _sections(float(cutoff_hz), float(sample_s))
    # scipy.signal.sosfiltfilt's default odd padding: 3 (2 n_sections + 1) samples, less
    # the sections' zeros and poles at the origin (none for a low-pass Butterworth).
    edge = 3 * (2 * sos.shape[0] + 1 - min(int((sos[:, 2] == 0).sum()),
                                           int((sos[:, 5] == 0).sum())))
    if uniform.shape[0] <= edge:
        raise ModelError(f"reaction history of {uniform.shape[0]} samples is too short to "
                         f"filter: need more than {edge}")
    return grid, sosfiltfilt(sos, zi, uniform, edge)


@lru_cache(maxsize=16)
def _sections(cutoff_hz: float, sample_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The filter's second-order sections and their step-response initial state
    (scipy.signal.sosfilt_zi), designed once per cut-off and sampling."""
    import scipy.signal  # here: its import costs ~0.5 s, which most of batrig never needs

    sos = scipy.signal.butter(ORDER, cutoff_hz, btype="low", fs=1.0 / sample_s, output="sos")
    zi = np.ascontiguousarray(scipy.signal.sosfilt_zi(sos))
    sos.setflags(write=False)
    zi.setflags(write=False)
    return sos, zi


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
