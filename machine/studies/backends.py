"""Where points are computed: a local pool of worker processes, or an existing Dask cluster.

Both compute in processes whose BLAS runs on one thread. That is not only for speed: the
solver's linear algebra (the bat's banded eigen-reduction in LAPACK, the response's blocked
stress products, scipy's dense eigh where a pencil needs it) may differ in its last bits
between one and several OpenBLAS threads (the dense eigh was seen to), so only pinned
processes give numbers that are the same on every backend and equal to the cache's. The
local pool pins its workers through their environment (it must be set before numpy loads,
hence when the fork server, or a spawned worker, starts;
the fork server starts with the first pool, inside its pinned environment); a Dask nanny
pins its workers by default (distributed's `nanny.pre-spawn-environ`). Every task also
holds BLAS to one thread itself where threadpoolctl is installed (solver/blas.py), so a
worker whose environment is not pinned computes the same bits; one that can do neither is
refused.

The solver's numba kernels release the GIL (`nogil=True`), but the Python around them
(set-up, the bat's modal solution, pickling) does not: two threads of one Dask worker
share one core's worth of that. A cluster whose workers run several threads is used, with
one warning line saying so (start workers as processes: `dask worker --nworkers N
--nthreads 1`). Points go to a cluster in runs of one bat, as to the local pool. The client
connects, checks the workers and has them load the solver's kernels on a thread of its own,
while the caller goes on (importing distributed alone takes a second); the first map waits.
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import math
import multiprocessing
import os
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from solver import blas
from solver.errors import BatrigError

from .cache import library_versions, solver_version
from .errors import ClusterError
from .points import Outcome, Point, evaluate

PINNED_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
# glibc's malloc gives each array above 128 kB fresh pages from the OS and returns them when
# freed; an impact makes and drops dozens of such arrays (histories of ~1000 samples x 60
# modes), so a worker spent ~600 page faults an impact zeroing memory it had just had. Below
# 32 MB every array comes from the heap, which keeps up to 128 MB it could return: 1.5 ms of
# a 30 ms impact here. Read when the fork server (or a spawned worker) starts; other C
# libraries ignore these names. Allocation moves no result: only where arrays live.
WORKER_MALLOC_ENV = {"MALLOC_MMAP_THRESHOLD_": str(32 << 20),
                     "MALLOC_TRIM_THRESHOLD_": str(128 << 20)}
RUNS_PER_WORKER = 12


def blas_environment() -> dict[str, str | None]:
    """This process's BLAS/OpenMP thread settings (None where unset)."""
    return {k: os.environ.get(k) for k in PINNED_ENV}


def is_pinned(env: dict[str, str | None]) -> bool:
    """True if a process with this environment runs BLAS on one thread."""
    # OpenBLAS falls back to OMP_NUM_THREADS when its own variable is unset.
    return env.get("OMP_NUM_THREADS") == "1" and all(
        env.get(k) in (None, "1") for k in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"))


def fingerprint() -> dict[str, Any]:
    """What must match between this process and a worker for their numbers to match."""
    return {"blas": blas_environment(), "limits_blas": blas.can_limit(),
            "solver": solver_version(), "libraries": library_versions()}


@contextlib.contextmanager
def _one_blas_thread() -> Iterator[None]:
    """The block with BLAS on one thread (threadpoolctl, or the environment); ClusterError
    where neither holds it so."""
    with blas.one_thread() as limited:
        env = blas_environment()
        if not limited and not is_pinned(env):
            raise ClusterError(
                f"worker pid {os.getpid()} runs BLAS on several threads ({env}); its numbers "
                "would differ in the last bits from the local run's: install threadpoolctl "
                "(a batrig dependency) or start workers with OMP_NUM_THREADS=1 "
                "OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 (a Dask nanny does)")
        yield


def evaluate_pinned(point: Point) -> Outcome:
    """evaluate(point) with BLAS on one thread, refusing to run where it cannot be."""
    with _one_blas_thread():
        return evaluate(point)


def _named(point: Point, get: Callable[[], Outcome]) -> Outcome:
    """get(), with a solver error's line prefixed by the point it failed on."""
    try:
        return get()
    except BatrigError as exc:
        raise type(exc)(f"{point.describe()}: {exc}") from None


def _ignore_interrupts() -> None:
    """Worker start-up: Ctrl-C is the parent's to handle (it cancels the sweep and stops us);
    the worker's exit skips the interpreter's teardown."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # A worker's teardown (numba's and llvmlite's modules, the solver's objects) takes longer
    # than half a second, and the pool's shutdown waits for it. By the time the interpreter
    # exits, the worker has sent its last result (the pool's result queue writes at once)
    # and holds nothing to flush: the last atexit handler registered runs first, and ends it.
    atexit.register(os._exit, 0)


def _ready() -> int:
    """A worker's first task: the solver and numba's cached kernels loaded before the sweep
    (already, if the worker forked from the fork server)."""
    from . import warmup  # noqa: F401

    return os.getpid()


def _context() -> multiprocessing.context.BaseContext:
    """The pool's start method: a fork server that has loaded the solver where the platform
    has one (workers fork from it in milliseconds), else spawn."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        # Read when the server starts (the first pool of this process); a server already
        # running keeps what it loaded.
        ctx.set_forkserver_preload([f"{__package__}.warmup"])
        return ctx
    return multiprocessing.get_context("spawn")


def _model(point: Any) -> Any:
    """What points share a worker's set-up by: the bat (or the ball of a wall point)."""
    model = getattr(point, "bat", None) or getattr(point, "ball", None)
    try:
        hash(model)
    except TypeError:
        return id(model)
    return model


def _modal_key(point: Any) -> Any:
    """What points share a bat's modal model by (solver.batmodal's cache): the location and
    the pivot (None for a wall point)."""
    if not hasattr(point, "location_m"):
        return None
    grip = getattr(point, "grip", None)
    try:
        hash(grip)
    except TypeError:
        grip = id(grip)
    return point.location_m, grip


def _cut(indices: list[int], points: Sequence[Any], size: int) -> list[list[int]]:
    """One bat's point indices in runs of about `size`, never splitting the points of one
    modal model (a sweep at two speeds visits each location twice), each model's points
    where its first point was."""
    models: dict[Any, list[int]] = {}
    for i in indices:
        models.setdefault(_modal_key(points[i]), []).append(i)
    out: list[list[int]] = [[]]
    for same in models.values():
        if len(out[-1]) + len(same) > size and out[-1]:
            out.append([])
        out[-1].extend(same)
    return out


def _tail(runs_: list[list[int]], points: Sequence[Any], workers: int,
          size: int) -> list[list[int]]:
    """runs_ (largest first) with the last ~`workers` runs' worth of points re-cut into runs of
    one modal model each, so that a batch ends on short runs and no worker waits long for
    the others' last run (a point or two, not a twelfth of a share)."""
    head = list(runs_)
    tail: list[list[int]] = []
    while head and sum(map(len, tail)) < workers * size:
        tail.insert(0, head.pop())
    # each run holds one bat: cut them one by one
    return head + sorted((r for run in tail for r in _cut(run, points, 1)), key=len,
                         reverse=True)


def runs(points: Sequence[Any], workers: int) -> list[list[int]]:
    """The indices of points cut into runs of one model (bat), each at most about 1/12 of a
    worker's share, largest first: each run goes to one worker whole. Within a bat's points,
    those at one location (and pivot) are consecutive, so that a worker builds the bat's
    modal model there once and its cache (solver.batmodal) serves the others."""
    groups: dict[Any, list[int]] = {}
    for i, p in enumerate(points):
        groups.setdefault((type(p).__name__, _model(p), getattr(p, "mesh", None)), []).append(i)
    # Twelve runs a worker: at the end of a batch a worker waits for the others at most a
    # twelfth of its share. A run costs one round trip and one pickled bat (pickle stores a
    # bat shared by a run's points once); a worker sets a bat up once for its runs in a row.
    size = max(1, math.ceil(len(points) / (RUNS_PER_WORKER * workers)))
    out = [run for g in groups.values() for run in _cut(g, points, size)]
    # stable: a bat's runs stay together
    return _tail(sorted(out, key=len, reverse=True), points, workers, size)


def _evaluate_run(points: Sequence[Point]) -> list[Outcome]:
    """evaluate_pinned of each point of a run, in order; an error names its point."""
    with _one_blas_thread():
        return [_named(p, functools.partial(evaluate, p)) for p in points]


@contextlib.contextmanager
def _pinned_environ() -> Iterator[None]:
    """os.environ with BLAS pinned to one thread (and the workers' malloc settings),
    restored afterwards."""
    env = {**PINNED_ENV, **WORKER_MALLOC_ENV}
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _in_thread(fn: Callable[[], Any], name: str) -> Future[Any]:
    """fn() started on a daemon thread of its own; its result (or error) as a Future."""
    fut: Future[Any] = Future()

    def body() -> None:
        try:
            fut.set_result(fn())
        except BaseException as exc:  # noqa: BLE001 - handed to whoever waits
            fut.set_exception(exc)

    threading.Thread(target=body, name=name, daemon=True).start()
    return fut


class LocalPool:
    """`workers` processes on this machine (forked from the fork server, or spawned), BLAS
    pinned; a context manager."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._environ = _pinned_environ()
        # Held for the pool's life: the executor spawns workers lazily, and each must see it.
        self._environ.__enter__()
        try:
            self._pool = ProcessPoolExecutor(workers, mp_context=_context(),
                                             initializer=_ignore_interrupts)
        except BaseException:
            self._environ.__exit__(None, None, None)
            raise
        # Submitting forks each worker there and then, and the first fork waits for the fork
        # server to load the solver and its kernels (1.5-3 s): on a thread of its own, so that
        # the caller goes on meanwhile (the static studies, the first figures). The first map
        # waits, and raises what a worker's start-up raised.
        pool = self._pool
        self._starting = _in_thread(lambda: [pool.submit(_ready) for _ in range(workers)],
                                    "batrig-pool-start")

    def wait_ready(self) -> None:
        """Block until every worker has started (raises what a start-up raised)."""
        for f in self._starting.result():
            f.result()

    def describe(self) -> str:
        """The backend in words, for the summary line."""
        return f"{self.workers} local worker process{'es' if self.workers != 1 else ''}"

    def map_unordered(self, points: Sequence[Any],
                      call: Callable[[Any], Any] = evaluate_pinned) -> Iterator[tuple[int, Any]]:
        """(index, call(point)) of every point, in the order they finish; `call` must be a
        module-level function (it is pickled to the workers) and points have describe()."""
        self.wait_ready()
        futures: dict[Future[Any], int] = {
            self._pool.submit(call, p): i for i, p in enumerate(points)}
        try:
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    yield futures[f], _named(points[futures[f]], f.result)
        finally:
            for f in futures:
                f.cancel()

    def map_points(self, points: Sequence[Point]) -> Iterator[tuple[int, Outcome]]:
        """(index, outcome) of every point, in the order they finish; points go out in runs
        of one bat (see runs), so a worker sets each bat up once per run."""
        self.wait_ready()
        chunks = runs(points, self.workers)
        futures = {self._pool.submit(_evaluate_run, [points[i] for i in c]): c for c in chunks}
        try:
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    yield from zip(futures[f], f.result(), strict=True)
        finally:
            for f in futures:
                f.cancel()

    def close(self) -> None:
        """Stop the workers (idempotent)."""
        pool = getattr(self, "_pool", None)
        if pool is not None:
            # the workers being forked must exist before the pool can stop them
            self._starting.exception()
            pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
            self._environ.__exit__(None, None, None)


def _mismatch(prints: dict[str, dict[str, Any]], local: dict[str, Any]) -> str | None:
    """Why these workers would not give this process's numbers, or None if they would."""
    if not prints:
        return "it has no workers"
    for worker, p in prints.items():
        if not is_pinned(p["blas"]) and not p.get("limits_blas"):
            return (f"worker {worker} runs BLAS on several threads ({p['blas']}) and has no "
                    "threadpoolctl to limit it, which changes the last bits of the results: "
                    "install batrig[dask] there, or start workers with a nanny (the default) "
                    "or with OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1")
        if p["solver"] != local["solver"] or p["libraries"] != local["libraries"]:
            return (f"worker {worker} runs another solver or numpy/scipy/numba version "
                    f"({p['libraries']} against {local['libraries']}), so its results would "
                    "not be this machine's: install the same batrig on every worker")
    return None


class DaskPool:
    """Points sent to an existing Dask distributed scheduler at `address`.

    With wait=False the constructor returns at once and connects on a thread of its own
    (importing distributed alone takes a second); the first map_points (or wait_ready)
    raises what connecting raised.
    """

    def __init__(self, address: str, timeout_s: float = 10.0, wait: bool = True) -> None:
        self.address = address
        self._client: Any = None
        self._warming: list[Any] = []  # the workers' warm-up tasks, held until closed
        self.warning: str | None = None
        self.n_workers = self.n_threads = 0
        self._closed = False
        self._ready = _in_thread(functools.partial(self._connect, timeout_s), "batrig-dask")
        if wait:
            self.wait_ready()

    def wait_ready(self) -> None:
        """Block until connected to a cluster whose workers give this process's numbers
        (raises ClusterError saying why not)."""
        self._ready.result()

    def _connect(self, timeout_s: float) -> None:
        address = self.address
        try:
            from distributed import Client
            from distributed.comm.addressing import parse_address, parse_host_port
        except ImportError:
            raise ClusterError("--scheduler needs Dask, an optional part of batrig: "
                               "pip install 'batrig[dask]'") from None
        try:
            # Checked first: a Client built on a malformed address hangs 20 s in its __del__.
            parse_host_port(parse_address(address)[1])
        except ValueError as exc:
            raise ClusterError(f"--scheduler '{address}' is not an address: {exc} (use "
                               "tcp://HOST:PORT)") from None
        try:
            client = Client(address, timeout=timeout_s, set_as_default=False)
        except Exception as exc:  # whatever fails here, the address is the cause
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise ClusterError(f"cannot use the Dask scheduler at '{address}': {reason}") from None
        self._client = client
        try:
            prints = client.run(fingerprint)
        except ImportError as exc:
            self._disconnect()
            raise ClusterError(f"the Dask workers at '{address}' cannot import batrig ({exc}): "
                               "install it, the same version, on every worker") from None
        except Exception as exc:
            self._disconnect()
            raise ClusterError(f"the Dask workers at '{address}' do not answer: {exc}") from None
        why = _mismatch(prints, fingerprint())
        if why is not None:
            self._disconnect()
            raise ClusterError(f"cannot use the Dask scheduler at '{address}': {why}")
        # Each worker loads the solver and its kernels now, as the local pool's fork server
        # does, rather than in its first point (at once where it already has).
        self._warming = [client.submit(_ready, workers=[w], allow_other_workers=False,
                                       pure=False) for w in prints]
        self.n_workers = len(prints)
        threads = client.nthreads()
        self.n_threads = sum(threads.values())
        many = {w: n for w, n in threads.items() if n > 1}
        self.warning = None if not many else (
            f"Dask scheduler {address}: {len(many)} of {len(threads)} workers run "
            f"{max(many.values())} threads; the solver's Python parts hold the GIL, so they "
            "share a core: start workers as processes (dask worker --nworkers N --nthreads 1)")

    def describe(self) -> str:
        """The backend in words, for the summary line."""
        return f"Dask scheduler {self.address} ({self.n_workers} workers)"

    def map_points(self, points: Sequence[Point]) -> Iterator[tuple[int, Outcome]]:
        """(index, outcome) of every point, in the order they finish; points go out in runs
        of one bat (see runs), as to the local pool."""
        self.wait_ready()
        from distributed import as_completed

        chunks = runs(points, max(1, self.n_threads))
        # pure=False: a run is whole models; hashing them for Dask's keys would cost more
        # than it saves, and the runner already removed duplicates.
        futures = self._client.map(_evaluate_run, [[points[i] for i in c] for c in chunks],
                                   pure=False)
        index = {f.key: c for f, c in zip(futures, chunks, strict=True)}
        try:
            # The client's own loop: this client is not the process's default one. Results
            # are fetched on that loop as each run ends, not when this thread asks.
            for f, result in as_completed(futures, loop=self._client.loop, with_results=True):
                yield from zip(index[f.key], result, strict=True)
        finally:
            self._client.cancel(futures)

    def _disconnect(self) -> None:
        client, self._client = self._client, None
        self._warming = []
        if client is not None:
            client.close()

    def close(self) -> None:
        """Disconnect from the scheduler (the cluster keeps running; idempotent); waits for
        a connection still being made."""
        if self._closed:
            return
        self._closed = True
        self._ready.exception()  # connected, or failed (its error is the first map's)
        self._disconnect()
