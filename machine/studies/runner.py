"""Runs a study's points: memory, then the cache, then a backend for what is left.

Results come back in the order of the points, whatever order the workers finish in, so a
parallel or distributed run gives the same lists as a serial one. The backend starts only
when something must be computed: a run that the cache answers whole spawns nothing.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from .cache import ResultCache, cache_key
from .errors import StudyError

# Threads that write computed outcomes to the cache. An entry is written whole and flushed
# to disk (two fsyncs, 10-15 ms on a busy disk): in the result loop, that would hold back a
# sweep whose points take less; fsyncs on four threads overlap (3 ms an entry here).
WRITERS = 4

if TYPE_CHECKING:
    from .backends import DaskPool, LocalPool
    from .points import Outcome, Point


class Progress(Protocol):
    """Where a runner reports its work (a progress bar, or nothing)."""

    def add(self, points: int) -> None:
        """More points to do."""

    def advance(self, points: int) -> None:
        """Points done."""


class NoProgress:
    """A Progress that shows nothing."""

    def add(self, points: int) -> None:
        """Ignore."""

    def advance(self, points: int) -> None:
        """Ignore."""


@dataclass
class RunStats:
    """What a runner did: points computed, read from the cache, reused; backend wall time (s)."""

    computed: int = 0
    from_cache: int = 0
    reused: int = 0
    compute_s: float = 0.0


class Runner:
    """The sweep runner of a CLI invocation; a context manager that owns its backend."""

    def __init__(self, workers: int = 1, scheduler: str | None = None,
                 cache: ResultCache | None = None, read_cache: bool = True) -> None:
        if scheduler is None and workers < 1:
            raise StudyError(f"--workers {workers} is not allowed: use 1 or more")
        self.workers = workers
        self.scheduler = scheduler
        self.cache = cache
        self.read_cache = read_cache
        self.stats = RunStats()
        self._memo: dict[str, Outcome] = {}
        self._backend: LocalPool | DaskPool | None = None
        self._asked: list[str] = []  # the key of every point asked for, in order
        self._accounted: set[str] = set()  # keys counted from a stored study, not in memory
        self._writer: ThreadPoolExecutor | None = None
        self._stores: list[Future[None]] = []
        self.warnings: list[str] = []  # what the backend warned of (threaded Dask workers)

    def __enter__(self) -> Runner:
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        # On an error already in flight, a failed store must not hide it.
        self.close(raise_store_errors=exc_type is None)

    def close(self, raise_store_errors: bool = True) -> None:
        """Wait for the outcomes to be stored and stop the backend if one was started
        (idempotent); raises what storing an outcome raised."""
        try:
            self.flush() if raise_store_errors else self._drop_stores()
        finally:
            if self._writer is not None:
                self._writer.shutdown(wait=True)
                self._writer = None
            if self._backend is not None:
                self._backend.close()
                self._backend = None

    def flush(self) -> None:
        """Wait until every outcome computed so far is in the cache; raises what storing one
        raised (StudyError naming the file)."""
        stores, self._stores = self._stores, []
        for f in stores:
            f.result()

    def _drop_stores(self) -> None:
        stores, self._stores = self._stores, []
        for f in stores:
            f.exception()  # waited for, its error dropped

    def _store(self, key: str, outcome: Outcome) -> None:
        """Write an outcome to the cache on a writer thread."""
        assert self.cache is not None
        if self._writer is None:
            self._writer = ThreadPoolExecutor(WRITERS, thread_name_prefix="batrig-cache")
        self._stores.append(self._writer.submit(self.cache.write, key, outcome))

    def describe(self) -> str:
        """Where the points are computed, in words."""
        if self.scheduler is not None:
            return f"Dask scheduler {self.scheduler}"
        return f"{self.workers} local worker process{'es' if self.workers != 1 else ''}"

    def start(self) -> None:
        """Start the backend now: its workers start while the caller goes on (idempotent)."""
        self._started()

    def mark(self) -> int:
        """A mark in the log of points asked for (see keys_since)."""
        return len(self._asked)

    def keys_since(self, mark: int) -> tuple[str, ...]:
        """The keys of the points asked for since `mark`, in order, repeats included."""
        return tuple(self._asked[mark:])

    def account(self, keys: Sequence[str], progress: Progress | None = None) -> None:
        """Count points a stored study answered (keys as keys_since gave them) as run() would
        have counted them from the cache: shared if already seen, else from the cache."""
        progress = progress or NoProgress()
        progress.add(len(keys))
        for key in keys:
            if key in self._memo or key in self._accounted:
                self.stats.reused += 1
            else:
                self._accounted.add(key)
                self.stats.from_cache += 1
        self._asked.extend(keys)
        progress.advance(len(keys))

    def _started(self) -> LocalPool | DaskPool:
        if self._backend is None:
            # Imported here: a run that the cache answers needs no pool.
            from .backends import DaskPool, LocalPool

            # Either pool starts on a thread of its own while the caller goes on.
            self._backend = (DaskPool(self.scheduler, wait=False) if self.scheduler is not None
                             else LocalPool(self.workers))
        return self._backend

    def run(self, points: Sequence[Point], progress: Progress | None = None) -> list[Outcome]:
        """The outcome of every point, in order."""
        progress = progress or NoProgress()
        progress.add(len(points))
        keys = [cache_key(p) for p in points]
        self._asked.extend(keys)
        todo: dict[str, Point] = {}
        for key, point in zip(keys, points, strict=True):
            if key in self._memo or key in todo:
                self.stats.reused += 1
                continue
            hit = self.cache.read(key) if (self.cache is not None and self.read_cache) else None
            if hit is not None:
                self._memo[key] = hit
                # a point a stored study already counted is shared, as if it were in memory
                if key in self._accounted:
                    self.stats.reused += 1
                else:
                    self.stats.from_cache += 1
            else:
                todo[key] = point
        progress.advance(len(points) - len(todo))
        if todo:
            self._compute(todo, progress)
        return [self._memo[k] for k in keys]

    def _compute(self, todo: dict[str, Point], progress: Progress) -> None:
        backend = self._started()
        order = list(todo)
        pts = [todo[k] for k in order]
        t0 = time.perf_counter()
        try:
            for i, outcome in backend.map_points(pts):
                key = order[i]
                self._memo[key] = outcome
                if self.cache is not None:
                    self._store(key, outcome)
                self.stats.computed += 1
                progress.advance(1)
        finally:
            self.stats.compute_s += time.perf_counter() - t0
        # known once the backend is ready (a Dask pool connects on a thread of its own)
        warning = getattr(backend, "warning", None)
        if warning and warning not in self.warnings:
            self.warnings.append(warning)
