"""plc.stillness.AngleTrack answers as looking at every entry in the window does."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from plc.stillness import AngleTrack

MS = 1_000_000


def naive_still_for(kept: list[tuple[int, float, float]], band: float, window_ns: int,
                    now_ns: int) -> bool:
    """The definition, over the entries (time, low, high) a track keeps: the range over
    those within the window, under the band."""
    recent = [a for a in kept if now_ns - a[0] <= window_ns]
    if not recent or now_ns - kept[0][0] < window_ns:
        return False
    return max(a[2] for a in recent) - min(a[1] for a in recent) < band


@pytest.mark.parametrize("seed", range(6))
def test_still_for_is_the_range_over_the_window(seed: int) -> None:
    rng = np.random.default_rng(seed)
    track = AngleTrack(0.25, 1000 * MS)
    kept: deque[tuple[int, float, float]] = deque()  # those within keep_ns of the newest
    angle, t = 0.0, 0
    for _ in range(6000):
        t += int(rng.choice([0, 800_000, 1_000_000, 3_000_000, 50 * MS], p=[.1, .5, .3, .09, .01]))
        mode = rng.integers(0, 10)
        if mode == 0:
            angle += float(rng.normal(0.0, 5.0))  # the bat swings
        elif mode == 1:
            angle += float(rng.normal(0.0, 0.2))
        # now and then one frame's samples spread wider than the band (a fast swing)
        samples = angle + rng.normal(0.0, 0.02 if rng.integers(0, 50) else 0.3, 4)
        track.add(t, float(samples.min()), float(samples.max()))
        kept.append((t, float(samples.min()), float(samples.max())))
        while t - kept[0][0] > track.keep_ns:
            kept.popleft()
        assert len(track.times) == len(kept)
        for window in (30 * MS, 200 * MS, 1000 * MS):
            for now in (t, t + int(rng.integers(0, 300 * MS))):
                assert track.still_for(window, now) == naive_still_for(kept, track.band, window,
                                                                       now)


def test_empty_and_short_histories_are_not_still() -> None:
    track = AngleTrack(0.25, 1000 * MS)
    assert not track.still_for(200 * MS, 0)
    track.add(0, 1.0, 1.1)
    assert not track.still_for(200 * MS, 100 * MS)  # not 200 ms of history yet
    assert track.still_for(200 * MS, 200 * MS)
    assert not track.still_for(200 * MS, 201 * MS)  # no entry within the window
    track.add(250 * MS, 1.0, 1.3)  # one frame spans more than the band
    assert not track.still_for(200 * MS, 250 * MS)
