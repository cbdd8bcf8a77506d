"""The 2nd-order Butterworth low-pass section in closed form, and its steady-state start.

Both of batrig's filters are this one shape: the pivot reaction's conditioning
(pivotfilter.py) and the field sensors' amplifiers (machine/devices/sampled.py). The
bilinear transform with a pre-warped cut-off gives the section directly; scipy.signal's
butter and lfilter_zi give the same to round-off (tests/test_solver_butterworth.py), but
importing scipy.signal costs ~0.6 s (it loads scipy.stats), more than a fresh `batrig
impact` spends on everything else but numba, and every study worker paid it at its start.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import ModelError

_SQRT2 = math.sqrt(2.0)


def lowpass_biquad(cutoff_hz: float, sample_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """(b, a), each (3,), of the 2nd-order Butterworth low-pass at cutoff_hz (Hz) for samples at
    sample_hz (Hz); a[0] = 1, unit gain at 0 Hz, -3 dB at the cut-off."""
    if not (math.isfinite(cutoff_hz) and math.isfinite(sample_hz)
            and 0.0 < cutoff_hz < 0.5 * sample_hz):
        raise ModelError(f"low-pass cut-off {cutoff_hz!r} Hz is not allowed at {sample_hz!r} Hz "
                         "sampling: use a frequency above 0 and below half the sampling rate")
    # The analogue prototype 1 / (s^2 + sqrt2 s + 1) at the cut-off k that the bilinear
    # transform s = (1 - 1/z) / (1 + 1/z) maps onto cutoff_hz.
    k = math.tan(math.pi * cutoff_hz / sample_hz)
    k2 = k * k
    norm = 1.0 / (1.0 + _SQRT2 * k + k2)
    b0 = k2 * norm
    b = np.array([b0, 2.0 * b0, b0])
    a = np.array([1.0, 2.0 * (k2 - 1.0) * norm, (1.0 - _SQRT2 * k + k2) * norm])
    return b, a


def step_state(b: np.ndarray, a: np.ndarray) -> np.ndarray:
    """(2,) state of a biquad (transposed direct form II, a[0] = 1) that has settled on a unit
    input: scipy.signal.lfilter_zi's, from its 2x2 system solved by hand."""
    # (I - companion(a)^T) z = b[1:] - a[1:] b[0], with companion(a)^T = [[-a1, 1], [-a2, 0]].
    r1 = b[1] - a[1] * b[0]
    r2 = b[2] - a[2] * b[0]
    z1 = (r1 + r2) / (1.0 + a[1] + a[2])
    return np.array([z1, r2 - a[2] * z1])
