"""The closed-form 2nd-order Butterworth section against scipy.signal's design."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from solver.butterworth import lowpass_biquad, step_state
from solver.errors import ModelError

EPS = np.finfo(float).eps
# Cut-offs from 1e-4 to 0.49 of the sampling rate, at the rates batrig filters at (the
# response's 5 us grid, the plant's 20 us step) and a few others.
CASES = [(fc, fs) for fs in (1e3, 5e4, 2e5) for fc in np.geomspace(1e-4 * fs, 0.49 * fs, 25)]


@pytest.mark.parametrize(("cutoff_hz", "sample_hz"), CASES)
def test_section_and_start_are_scipys_to_round_off(cutoff_hz: float, sample_hz: float) -> None:
    # The coefficients come from ~10 roundings each by either route (scipy's via poles and
    # the bilinear transform of zeros and poles): 64 eps covers them (measured <= 14 eps).
    # The start state solves a 2x2 system whose condition is 1 / (1 + a1 + a2), 1e7 at
    # 1e-4 of the sampling rate: both routes then carry eps times that, and the coefficients'
    # own differences enter it too, so 256 eps / (1 + a1 + a2) (measured <= 50).
    b, a = lowpass_biquad(cutoff_hz, sample_hz)
    b_ref, a_ref = scipy.signal.butter(2, cutoff_hz, fs=sample_hz)
    assert np.all(np.abs(b - b_ref) <= 64 * EPS * np.abs(b_ref))
    assert np.all(np.abs(a - a_ref) <= 64 * EPS * np.abs(a_ref))
    z, z_ref = step_state(b, a), scipy.signal.lfilter_zi(b_ref, a_ref)
    bound = 256 * EPS / (1.0 + a[1] + a[2]) * np.max(np.abs(z_ref))
    assert np.all(np.abs(z - z_ref) <= bound)


def test_section_is_a_unit_gain_low_pass_with_minus_3_db_at_the_cut_off() -> None:
    # Butterworth: |H| = 1 at 0 Hz, 1/sqrt(2) at the cut-off, and a settled state gives the
    # unit output from the first sample (lfilter with zi = the step state).
    b, a = lowpass_biquad(300.0, 2e5)
    _, h = scipy.signal.freqz(b, a, worN=[0.0, 300.0], fs=2e5)
    assert abs(h[0]) == pytest.approx(1.0, abs=1e-12)
    assert abs(h[1]) == pytest.approx(2**-0.5, abs=1e-12)
    y, _ = scipy.signal.lfilter(b, a, np.ones(50), zi=step_state(b, a))
    assert np.max(np.abs(y - 1.0)) < 1e-9


@pytest.mark.parametrize("cutoff_hz", [0.0, -1.0, 1e5, float("nan")])
def test_a_cut_off_outside_0_to_nyquist_is_refused(cutoff_hz: float) -> None:
    with pytest.raises(ModelError, match="below half the sampling rate"):
        lowpass_biquad(cutoff_hz, 2e5)
