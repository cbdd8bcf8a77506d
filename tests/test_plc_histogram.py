"""plc.histogram: fixed memory, and percentiles within the stated bucket resolution."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plc.histogram import Histogram


def filled(values) -> Histogram:
    h = Histogram()
    for v in values:
        h.record(int(v))
    return h


@pytest.mark.parametrize("q", [0, 1, 10, 50, 90, 99, 99.9, 100])
def test_percentiles_against_numpy(q) -> None:
    # Scan-time-like samples: lognormal around 60 us with a long tail to tens of ms.
    x = np.random.default_rng(7).lognormal(11.0, 1.5, 20_000).astype(np.int64)
    h = filled(x)
    ref = float(np.percentile(x, q, method="inverted_cdf"))  # the nearest-rank sample
    # The stated resolution: half the width of the bucket holding that sample.
    assert abs(h.percentile(q) - ref) <= h.resolution(ref)
    assert h.max == x.max() and h.min == x.min() and h.count == len(x)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 10**11), min_size=1, max_size=300),
       st.floats(0.0, 100.0))
def test_any_values_any_percentile(values, q) -> None:
    # Values past max_value (60 s) are counted in the last bucket: not resolved, but the
    # extremes stay exact and a percentile never leaves [min, max].
    h = filled(values)
    got = h.percentile(q)
    assert min(values) <= got <= max(values)
    ref = float(np.percentile(values, q, method="inverted_cdf"))
    if ref <= 60e9:
        assert abs(got - ref) <= h.resolution(ref)


def test_resolution_is_relative_above_the_linear_range() -> None:
    h = Histogram(unit=1000, sub_bits=5)
    # One unit (1 us) below 64 units; above, a bucket is at most 1/32 of its values.
    assert h.resolution(10_000) == 500
    for v in (100_000, 1_234_567, 10**9):
        assert h.resolution(v) <= v / 64


def test_memory_is_fixed() -> None:
    h = Histogram()
    n = len(h.counts)
    for v in range(0, 10**10, 10**6):
        h.record(v)
    assert len(h.counts) == n and h.count == 10**4


def test_merge_is_the_histogram_of_both() -> None:
    a, b = filled(range(0, 5000, 7)), filled(range(3, 90_000, 11))
    both = filled([*range(0, 5000, 7), *range(3, 90_000, 11)])
    a.merge(b)
    assert a.counts == both.counts and (a.min, a.max, a.count) == (both.min, both.max,
                                                                    both.count)


def test_empty_and_bad_queries() -> None:
    h = Histogram()
    assert math.isnan(h.percentile(50)) and h.summary_ms("scan") == {}
    with pytest.raises(ValueError, match="percentile"):
        h.percentile(101)
