"""The pivot reaction's zero-phase low-pass: scipy's filter, computed in one kernel."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from solver.errors import ModelError
from solver.pivotfilter import _sections, lowpass
from solver.pivotfilter_kernels import sosfiltfilt


@pytest.mark.parametrize(("cutoff_hz", "n"), [(300.0, 10), (300.0, 1011), (2000.0, 4000)])
def test_kernel_is_scipys_filtfilt_to_the_bit(cutoff_hz: float, n: int) -> None:
    # The kernel does scipy.signal.sosfiltfilt's arithmetic in its order (odd padding,
    # step-response initial state, forward then backward): on x86-64 the two are equal to
    # the bit. A scipy built with fused multiply-adds (the default where FMA is baseline,
    # as on ARM) rounds each step differently: 1e-13 of the signal's size is that rounding
    # over a few thousand steps of a filter whose gain is 1, and no wrong coefficient,
    # padding or direction comes near it. n = 10 is the shortest history the default
    # padding (9 samples) allows. The start state is scipy's too (ours differs by round-off
    # amplified by the section's conditioning: tests/test_solver_butterworth.py).
    sos, _, _ = _sections(cutoff_hz, 5e-6)
    zi = np.ascontiguousarray(scipy.signal.sosfilt_zi(sos.copy()))
    x = 1e3 * np.random.default_rng(n).standard_normal(n)
    ours, theirs = sosfiltfilt(sos, zi, x, 9), scipy.signal.sosfiltfilt(sos.copy(), x)
    assert np.max(np.abs(ours - theirs)) <= 1e-13 * np.max(np.abs(x))


def test_lowpass_keeps_the_slow_part_and_refuses_a_short_history() -> None:
    # A 20 Hz sine under a 300 Hz cut-off passes with its amplitude (forward and backward,
    # the gain is 1 / (1 + (20/300)^4) = 1 - 2e-5) and no phase shift: within 1e-4 away
    # from the ends. 9 samples cannot be padded.
    t = np.arange(0.0, 0.1, 5e-6)
    grid, y = lowpass(t, np.sin(2 * np.pi * 20.0 * t), 300.0, 5e-6)
    inner = slice(len(t) // 4, 3 * len(t) // 4)
    assert np.max(np.abs(y[inner] - np.sin(2 * np.pi * 20.0 * grid[inner]))) < 1e-4
    with pytest.raises(ModelError, match="too short"):
        lowpass(t[:9], np.zeros(9), 300.0, 5e-6)


def test_filter_peak_is_the_filtered_maximum() -> None:
    # The kernel's running peak is max |y| exactly, and a NaN propagates as np.max's does.
    from solver.pivotfilter_kernels import sosfiltfilt_peak

    sos, zi, edge = _sections(300.0, 5e-6)
    x = 1e3 * np.random.default_rng(5).standard_normal(500)
    y, peak = sosfiltfilt_peak(sos, zi, x, edge)
    assert np.array_equal(y, sosfiltfilt(sos, zi, x, edge))
    assert peak == np.max(np.abs(y))
    x[250] = np.nan
    assert np.isnan(sosfiltfilt_peak(sos, zi, x, edge)[1])
