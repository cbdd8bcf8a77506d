"""A log-linear histogram of non-negative integers (times in ns): fixed memory, O(1) record.

A real-time loop must not keep a list that grows with every cycle. Values are counted in
units of `unit` (1 us for scan times); below 2 * 2**sub_bits units each unit has its own
bucket, above that every power of two is split into 2**sub_bits buckets (HdrHistogram's
layout), so a bucket is never wider than 1/2**sub_bits of the values in it. Percentiles
are the midpoint of the bucket holding the nearest-rank sample, clipped to the exact
minimum and maximum, which are kept as they are: a percentile is within half a bucket of
the sample numpy's `percentile(method="inverted_cdf")` gives (see `resolution`).
"""

from __future__ import annotations

import math
from itertools import accumulate


class Histogram:
    """Counts of values (ints >= 0) in log-linear buckets; percentile with a stated error."""

    __slots__ = ("unit", "sub_bits", "counts", "count", "total", "min", "max", "_sub",
                 "_linear", "_top")

    def __init__(self, unit: int = 1000, sub_bits: int = 5, max_value: int = 60 * 10**9) -> None:
        if unit < 1 or sub_bits < 1 or max_value < unit:
            raise ValueError(f"histogram unit {unit}, sub_bits {sub_bits}, max {max_value}: "
                             "need unit >= 1, sub_bits >= 1, max >= unit")
        self.unit = unit
        self.sub_bits = sub_bits
        self._sub = 1 << sub_bits
        self._linear = 2 * self._sub  # values below this many units: one bucket per unit
        self._top = self._index(max_value // unit)  # larger values land in the last bucket
        self.counts = [0] * (self._top + 1)
        self.count = 0
        self.total = 0
        self.min: int | None = None
        self.max: int | None = None

    def _index(self, u: int) -> int:
        if u < self._linear:
            return u
        shift = u.bit_length() - self.sub_bits - 1
        return shift * self._sub + (u >> shift)

    def _bounds(self, index: int) -> tuple[int, int]:
        """[lo, hi) of a bucket, in units."""
        if index < self._linear:
            return index, index + 1
        shift, mantissa = divmod(index, self._sub)
        shift -= 1
        lo = (mantissa + self._sub) << shift
        return lo, lo + (1 << shift)

    def record(self, value: int) -> None:
        """Count one value (ns, or whatever unit the caller keeps; negative counts as 0)."""
        if value < 0:
            value = 0
        i = self._index(value // self.unit)
        self.counts[i if i < self._top else self._top] += 1
        self.count += 1
        self.total += value
        if self.max is None or value > self.max:
            self.max = value
        if self.min is None or value < self.min:
            self.min = value

    def merge(self, other: Histogram) -> None:
        """Add another histogram's counts (same unit and sub_bits) to this one."""
        if (other.unit, other.sub_bits, len(other.counts)) != (
                self.unit, self.sub_bits, len(self.counts)):
            raise ValueError("histograms of different layouts cannot be merged")
        self.counts = [a + b for a, b in zip(self.counts, other.counts, strict=True)]
        self.count += other.count
        self.total += other.total
        for v in (other.min, other.max):
            if v is not None:
                self.min = v if self.min is None else min(self.min, v)
                self.max = v if self.max is None else max(self.max, v)

    def percentile(self, q: float) -> float:
        """The q-th percentile (0..100) of the recorded values, NaN when there are none."""
        if not 0.0 <= q <= 100.0:
            raise ValueError(f"percentile {q} is outside 0..100")
        if self.count == 0:
            return math.nan
        rank = max(1, math.ceil(q / 100.0 * self.count))  # nearest rank, 1-based
        if rank == 1 or rank == self.count:  # the extremes are kept exactly
            return float(self.min if rank == 1 else self.max)  # type: ignore[arg-type]
        for i, seen in enumerate(accumulate(self.counts)):
            if seen >= rank:
                lo, hi = self._bounds(i)
                mid = 0.5 * (lo + hi) * self.unit
                return float(min(max(mid, self.min), self.max))  # type: ignore[type-var]
        return float(self.max)  # type: ignore[arg-type]  # unreachable: counts sum to count

    def resolution(self, value: float) -> float:
        """Largest error of a percentile near `value`: half its bucket's width (same unit)."""
        lo, hi = self._bounds(min(self._index(int(value) // self.unit), self._top))
        return 0.5 * (hi - lo) * self.unit

    def mean(self) -> float:
        """Mean of the recorded values, NaN when there are none."""
        return self.total / self.count if self.count else math.nan

    def summary_ms(self, prefix: str, scale: float = 1e-6) -> dict[str, float]:
        """p50, p99, max and mean as {prefix_p50_ms: ...}: values scaled by `scale` (ns->ms)."""
        if self.count == 0:
            return {}
        return {f"{prefix}_p50_ms": self.percentile(50) * scale,
                f"{prefix}_p99_ms": self.percentile(99) * scale,
                f"{prefix}_max_ms": float(self.max) * scale,  # type: ignore[arg-type]
                f"{prefix}_mean_ms": self.mean() * scale}
