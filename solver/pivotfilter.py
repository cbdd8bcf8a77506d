"""The pivot reaction low-passed as a load cell's conditioning would show it.

A 2nd-order Butterworth run forward and backward (scipy.signal.sosfiltfilt: zero phase, so
the filtered peak is not delayed, and the magnitude response is squared, -6 dB at the
cut-off). The reaction's samples are not uniform (the FE ball's steps, then the response
tail), so it is first interpolated onto a uniform grid of the tail's spacing. The
forward-backward pass is one numba kernel (pivotfilter_kernels) doing scipy's arithmetic
in scipy's order (its result is scipy's to the bit here): scipy's own call spends ~0.3 ms
an impact in Python around ~20 us of filtering. This module loads neither numba nor scipy
when imported (the studies read DEFAULT_CUTOFF_HZ from it without computing anything).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .butterworth import lowpass_biquad, step_state
from .errors import ModelError

DEFAULT_CUTOFF_HZ = 300.0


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
    grid, filtered, _ = lowpass_peak(t_s, signal, cutoff_hz, sample_s)
    return grid, filtered


def lowpass_peak(t_s: np.ndarray, signal: np.ndarray, cutoff_hz: float,
                 sample_s: float) -> tuple[np.ndarray, np.ndarray, float]:
    """lowpass's (times s, filtered signal) and the filtered signal's largest magnitude, for
    a cut-off already passed by check_cutoff (Hz; sample_s s)."""
    grid = np.arange(t_s[0], t_s[-1] + 0.5 * sample_s, sample_s)
    uniform = np.interp(grid, t_s, signal)
    sos, zi, edge = _sections(float(cutoff_hz), float(sample_s))
    if uniform.shape[0] <= edge:
        raise ModelError(f"reaction history of {uniform.shape[0]} samples is too short to "
                         f"filter: need more than {edge}")
    from .pivotfilter_kernels import sosfiltfilt_peak  # numba: loaded only where a filter runs

    filtered, peak = sosfiltfilt_peak(sos, zi, uniform, edge)
    return grid, filtered, peak


@lru_cache(maxsize=16)
def _sections(cutoff_hz: float, sample_s: float) -> tuple[np.ndarray, np.ndarray, int]:
    """The filter's second-order section (1, 6), its step-response initial state (1, 2)
    (scipy.signal's butter and sosfilt_zi, to round-off) and the padding (samples at each
    end), designed once per cut-off and sampling."""
    b, a = lowpass_biquad(cutoff_hz, 1.0 / sample_s)
    sos = np.concatenate([b, a])[np.newaxis, :]
    # One section: sosfilt_zi's scale (the DC gain of the sections before it) is 1.
    zi = step_state(b, a)[np.newaxis, :]
    sos.setflags(write=False)
    zi.setflags(write=False)
    # scipy.signal.sosfiltfilt's default odd padding: 3 (2 n_sections + 1) samples, less
    # the sections' zeros and poles at the origin (none for a low-pass Butterworth).
    edge = 3 * (2 * sos.shape[0] + 1 - min(int((sos[:, 2] == 0).sum()),
                                           int((sos[:, 5] == 0).sum())))
    return sos, zi, edge
