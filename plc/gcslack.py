"""Python's garbage collector kept out of a cyclic loop's deadlines.

Left automatic, the collector runs whenever allocations pass its threshold: inside a
scan, for 0.1-10 ms (a full collection of everything the imports built takes the
longest). Here the objects that live for the whole run (modules, the DBC, the program)
are frozen after set-up (gc.freeze: never scanned again), automatic collection is off
while the loop runs, and the loop calls `collect_in_slack` after each scan with the time
left before its next deadline: the generation that is due is collected only when it fits,
judged by the longest collection of that generation seen so far, else the highest younger
one that fits. Collections are counted, so are the deferred ones, and so are automatic
ones (gc.callbacks), which must stay at zero.
"""

from __future__ import annotations

import gc
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

# First guesses of a collection's time (ns) by generation, before one has been timed:
# after freeze(), with everything `batrig plc` imports, 7000 new objects of cycles took
# 110 us to collect in gen 0, 140 us in gen 1, 0.4-0.7 ms in gen 2 (loaded 2-core
# machine); a gen 0 of the default 700 objects takes a tenth of that.
FIRST_GUESS_NS = (100_000, 200_000, 1_000_000)
MARGIN = 2.0  # a collection runs only if the time left is this many times its longest


class SlackCollector:
    """Runs due garbage collections only in a loop's idle time; counts what it did."""

    def __init__(self) -> None:
        self.collections = [0, 0, 0]  # by generation, run in slack
        self.deferred = 0  # due but no room before the next deadline
        self.automatic = 0  # collections the interpreter started itself (should be 0)
        self.longest_ns = list(FIRST_GUESS_NS)
        self._timed = [False, False, False]
        self._ours = False

    def _callback(self, phase: str, info: dict[str, Any]) -> None:
        if phase == "start" and not self._ours:
            self.automatic += 1

    @contextmanager
    def deferred_collection(self) -> Iterator[SlackCollector]:
        """Freeze what lives now, turn automatic collection off; undo both after the block."""
        was_enabled = gc.isenabled()
        gc.collect()
        gc.freeze()
        gc.disable()
        gc.callbacks.append(self._callback)
        try:
            yield self
        finally:
            gc.callbacks.remove(self._callback)
            gc.unfreeze()
            if was_enabled:
                gc.enable()

    def due(self) -> int | None:
        """The generation the interpreter's thresholds say is due, or None."""
        t0, t1, t2 = gc.get_threshold()
        c0, c1, c2 = gc.get_count()
        if t0 == 0 or c0 < t0:
            return None
        return 2 if c2 >= t2 and c1 >= t1 else 1 if c1 >= t1 else 0

    def collect_in_slack(self, time_left_ns: int) -> None:
        """Collect the due generation if it fits in time_left_ns (ns), else a younger one that
        does (the due one counted deferred)."""
        due = self.due()
        if due is None:
            return
        gen = next((g for g in range(due, -1, -1)
                    if time_left_ns >= MARGIN * self.longest_ns[g]), None)
        if gen != due:
            self.deferred += 1
        if gen is None:
            return
        self._ours = True
        t0 = time.monotonic_ns()
        gc.collect(gen)
        took = time.monotonic_ns() - t0
        self._ours = False
        self.collections[gen] += 1
        # the first measured figure replaces the guess; later ones can only raise it
        self.longest_ns[gen] = took if not self._timed[gen] else max(self.longest_ns[gen], took)
        self._timed[gen] = True

    def summary(self) -> dict[str, object]:
        """Counts for a report: collections by generation, deferred, automatic."""
        return {"gc_collections": list(self.collections), "gc_deferred": self.deferred,
                "gc_automatic": self.automatic,
                "gc_longest_ms": [round(t * 1e-6, 3) for t in self.longest_ns]}
