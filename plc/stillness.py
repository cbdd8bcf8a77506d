"""Is the bat still? The range of the measured angle over a trailing window, at O(1) a query.

The supervisor asks every scan, in several states, whether the angle stayed within a band
over the last window (the home-and-still check, the stop at the turn). Going through the
kept history (a second: ~1250 frames) at each question cost more than the rest of a scan.

The range over a trailing window only grows with the window, so one boundary answers
every window: the longest run of newest entries whose range (highest minus lowest) is
under the band, kept up to date as entries come in with two monotonic queues of the run's
highs and lows. A window is still when every entry in it lies in that run, i.e. when the
entry just before the run is older than the window. The answers are those of looking at
every entry in the window (tests/test_plc_stillness.py checks it).
"""

from __future__ import annotations

from collections import deque


class AngleTrack:
    """Entries (time ns, lowest, highest angle of a frame) in time order, kept keep_ns."""

    def __init__(self, band: float, keep_ns: int) -> None:
        self.band = band
        self.keep_ns = keep_ns
        # the entries' times (their lows and highs that matter are in the queues below)
        self.times: deque[int] = deque()
        self._first = 0  # number of times[0]
        self._next = 0  # number of the next entry
        self._start = 0  # number of the first entry of the run under the band
        self._highs: deque[tuple[int, float]] = deque()  # (number, high), decreasing highs
        self._lows: deque[tuple[int, float]] = deque()  # (number, low), increasing lows

    def add(self, t_ns: int, low: float, high: float) -> None:
        """A new entry at t_ns; entries older than keep_ns before it are dropped."""
        n = self._next
        self._next = n + 1
        times, highs, lows = self.times, self._highs, self._lows
        times.append(t_ns)
        while highs and highs[-1][1] <= high:
            highs.pop()
        highs.append((n, high))
        while lows and lows[-1][1] >= low:
            lows.pop()
        lows.append((n, low))
        # The run loses its oldest entries while its range is not under the band: its range
        # only falls when the older of the two extremes leaves it, so it starts next after
        # that one (a newest entry wider than the band alone leaves the run empty).
        start, band = self._start, self.band
        while highs and highs[0][1] - lows[0][1] >= band:
            start = min(highs[0][0], lows[0][0]) + 1
            self._drop_before(start)
        first, keep = self._first, self.keep_ns
        while t_ns - times[0] > keep:
            times.popleft()
            first += 1
        self._first = first
        if start < first:  # the run reaches back past the oldest entry kept
            start = first
            self._drop_before(start)
        self._start = start

    def _drop_before(self, start: int) -> None:
        """Take the entries numbered below `start` out of the queues."""
        highs, lows = self._highs, self._lows
        while highs and highs[0][0] < start:
            highs.popleft()
        while lows and lows[0][0] < start:
            lows.popleft()

    def still_for(self, window_ns: int, now_ns: int) -> bool:
        """True when entries span at least window_ns back from now_ns and those within it
        (now - t <= window_ns; at least one) have a range under the band."""
        times = self.times
        if not times or now_ns - times[0] < window_ns:
            return False
        if now_ns - times[-1] > window_ns:
            return False  # no entry within the window
        before = self._start - 1  # the newest entry not in the run
        if before < self._first:
            return True
        return now_ns - times[before - self._first] > window_ns
