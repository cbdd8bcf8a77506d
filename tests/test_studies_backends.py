"""Sweeps give the same bits serially, in parallel, from the cache and on a Dask cluster."""

from __future__ import annotations

import gc
import os
import sys

import pytest

from machine.studies.backends import (
    PINNED_ENV,
    WORKER_MALLOC_ENV,
    DaskPool,
    LocalPool,
    _mismatch,
    evaluate_pinned,
    fingerprint,
    is_pinned,
    runs,
)
from machine.studies.cache import ResultCache
from machine.studies.errors import ClusterError
from machine.studies.points import ImpactPoint, WallPoint
from machine.studies.runner import Runner
from solver import blas
from solver.ball import load_ball
from solver.bat import load_bat
from solver.errors import ModelError

from .cli_helpers import run

TRAD, SYN = load_ball("traditional"), load_ball("synthetic")
POINTS = [ImpactPoint(load_bat("ash"), TRAD, x, 22.0, 27.0, "coarse") for x in (0.5, 0.65, 0.8)]
POINTS += [ImpactPoint(load_bat("aluminum"), TRAD, 0.7, 31.0, 27.0, "coarse"),
           WallPoint(SYN, 49.0, "coarse")]


@pytest.fixture(autouse=True)
def _finalize_dask_leftovers():
    """Collect after each test, so that the finalizers of the Dask clients, clusters and
    failed connections these tests leave run here. Run later, inside another test's
    ast.parse (matplotlib's style files, pytest's assertion rewriting), one that formats a
    traceback nests a second parse, which CPython 3.11.7's ast.parse turns into
    "SystemError: AST constructor recursion depth mismatch" (cpython#106905, fixed in
    3.11.8); seen as errors in tests/test_studies_studycache.py's set-up after this file."""
    yield
    gc.collect()


def same(a, b) -> bool:
    return len(a) == len(b) and all(x.same_as(y) for x, y in zip(a, b, strict=True))


@pytest.fixture(scope="module")
def serial():
    """The reference: every point on one worker process, no cache."""
    with Runner(1) as runner:
        return runner.run(POINTS)


@pytest.fixture(scope="module")
def cluster():
    """A Dask LocalCluster on loopback: two worker processes, one thread each."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as c:
        yield c.scheduler_address


def test_two_workers_give_the_serial_bits(serial) -> None:
    with Runner(2) as runner:
        # Reversed submission order: results still come back in the points' order.
        assert same(runner.run(POINTS[::-1])[::-1], serial)


def test_cached_run_gives_the_same_bits_and_starts_nothing(serial, tmp_path) -> None:
    with Runner(2, cache=ResultCache(tmp_path)) as first:
        assert same(first.run(POINTS), serial)
        assert first.stats.computed == len(POINTS)
    with Runner(2, cache=ResultCache(tmp_path)) as second:
        assert same(second.run(POINTS), serial)
        assert (second.stats.computed, second.stats.from_cache) == (0, len(POINTS))
        assert second._backend is None  # a run the cache answers spawns no process
    with Runner(2, cache=ResultCache(tmp_path), read_cache=False) as forced:  # --no-cache
        assert same(forced.run(POINTS), serial) and forced.stats.computed == len(POINTS)


def test_duplicates_are_computed_once(serial) -> None:
    with Runner(1) as runner:
        out = runner.run([POINTS[0], POINTS[1], POINTS[0]])
        assert runner.stats.computed == 2 and runner.stats.reused == 1
        assert out[2].same_as(serial[0])


def test_dask_cluster_gives_the_local_bits(serial, cluster) -> None:
    with Runner(scheduler=cluster) as runner:
        assert same(runner.run(POINTS), serial)
        assert "Dask" in runner._backend.describe()


def test_study_on_the_cluster_writes_the_local_csv(capsys, tmp_path, cluster) -> None:
    # The same study through the CLI, locally and on the cluster, without the cache:
    # the CSVs (floats written exactly) are byte-identical.
    common = ("study", "fig11", "--mesh", "coarse", "--locations", "500:800:150", "--no-cache",
              "--cache", str(tmp_path / "cache"))
    code, _, err = run(capsys, *common, "--out", str(tmp_path / "local"), "--workers", "2")
    assert code == 0, err
    code, _, err = run(capsys, *common, "--out", str(tmp_path / "dask"), "--scheduler", cluster)
    assert code == 0, err
    assert (tmp_path / "local" / "fig11.csv").read_bytes() == \
        (tmp_path / "dask" / "fig11.csv").read_bytes()


def test_process_workers_give_no_warning(cluster) -> None:
    pool = DaskPool(cluster)
    try:
        assert pool.warning is None and pool.n_threads == 2
    finally:
        pool.close()


def test_threaded_workers_are_warned_of(monkeypatch) -> None:
    # One worker of two threads in this process (pinned, so the pool takes it): a run
    # there shares one core's worth of Python, which the warning says.
    distributed = pytest.importorskip("distributed")
    for k, v in PINNED_ENV.items():
        monkeypatch.setenv(k, v)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp://", host="127.0.0.1",
                                  dashboard_address=None) as c:
        pool = DaskPool(c.scheduler_address)
        try:
            assert pool.warning is not None and "1 of 1 workers run 2 threads" in pool.warning
        finally:
            pool.close()


def test_the_kernels_release_the_gil() -> None:
    # A Dask worker's threads run the impact's kernels side by side only if they drop the GIL.
    from machine.plant import drive_kernel, pitcher_kernel
    from solver import ballfe_element, ballfe_kernels, batresponse_kernels

    for module in (ballfe_kernels, ballfe_element, batresponse_kernels, drive_kernel,
                   pitcher_kernel):
        kernels = [v for v in vars(module).values() if hasattr(v, "targetoptions")]
        assert kernels and all(k.targetoptions.get("nogil") for k in kernels), module.__name__


def test_unreachable_scheduler_is_one_clear_error() -> None:
    with pytest.raises(ClusterError, match="cannot use the Dask scheduler at 'tcp://127.0.0.1:9'"):
        DaskPool("tcp://127.0.0.1:9", timeout_s=1.0)
    # connecting on its own thread: the constructor returns, the first map raises
    pool = DaskPool("tcp://127.0.0.1:9", timeout_s=1.0, wait=False)
    with pytest.raises(ClusterError, match="cannot use the Dask scheduler"):
        list(pool.map_points(POINTS))
    pool.close()
    with pytest.raises(ClusterError, match="'nonsense' is not an address.*tcp://HOST:PORT"):
        DaskPool("nonsense")


def test_scheduler_without_dask_installed_is_one_clear_error(monkeypatch) -> None:
    # Dask is an optional extra: without it, --scheduler names the extra to install.
    monkeypatch.setitem(sys.modules, "distributed", None)  # import raises ImportError
    with pytest.raises(ClusterError, match=r"pip install 'batrig\[dask\]'"):
        DaskPool("tcp://127.0.0.1:9")


def test_workers_that_would_differ_are_refused() -> None:
    local = fingerprint()
    assert _mismatch({"w1": local, "w2": local}, local) is None
    assert "no workers" in _mismatch({}, local)
    other = {**local, "solver": "an older solver"}
    assert "another solver" in _mismatch({"w1": local, "w2": other}, local)
    loose = {**local, "blas": {"OMP_NUM_THREADS": None}}
    # a worker whose environment is not pinned is taken where its tasks limit BLAS themselves
    assert _mismatch({"w1": {**loose, "limits_blas": True}}, local) is None
    assert "several threads" in _mismatch({"w1": {**loose, "limits_blas": False}}, local)


def test_unpinned_blas_is_refused(monkeypatch) -> None:
    assert is_pinned({"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": None,
                      "MKL_NUM_THREADS": None})
    assert not is_pinned({"OMP_NUM_THREADS": None, "OPENBLAS_NUM_THREADS": "1",
                          "MKL_NUM_THREADS": "1"})
    assert not is_pinned({"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "2",
                          "MKL_NUM_THREADS": None})
    monkeypatch.setenv("OMP_NUM_THREADS", "4")
    monkeypatch.setattr(blas, "_controller", lambda: None)  # no threadpoolctl
    with pytest.raises(ClusterError, match="several threads.*threadpoolctl"):
        evaluate_pinned(POINTS[0])


def test_a_task_holds_blas_to_one_thread_and_restores_it(serial, monkeypatch) -> None:
    # threadpoolctl limits the loaded BLAS at run time: an unpinned
    # environment computes the pinned bits, and the process's own setting comes back after.
    pytest.importorskip("threadpoolctl")
    monkeypatch.setenv("OMP_NUM_THREADS", "4")
    # two threads, as in a worker that loaded numpy before any pinning (this process is
    # pinned by solver/__init__'s defaults)
    with blas._controller().limit(limits=2):
        before = blas.thread_counts()
        assert set(before) == {2}
        with blas.one_thread() as limited:
            assert limited and set(blas.thread_counts()) == {1}
        assert blas.thread_counts() == before
        assert evaluate_pinned(POINTS[-1]).same_as(serial[-1])


def test_pool_pins_its_workers_and_restores_the_parent(monkeypatch) -> None:
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    for name in WORKER_MALLOC_ENV:
        monkeypatch.delenv(name, raising=False)
    pool = LocalPool(1)
    try:
        (_, o), = list(pool.map_unordered([POINTS[-1]]))  # runs: the worker is pinned
        assert o["peak_force_N"] > 0
        # the worker's malloc keeps its arrays on the heap (set before its C library starts)
        names = list(WORKER_MALLOC_ENV)
        got = dict(zip(names, (v for _, v in sorted(pool.map_unordered(names, os.getenv))),
                       strict=True))
        assert got == WORKER_MALLOC_ENV
    finally:
        pool.close()
    assert os.environ["OMP_NUM_THREADS"] == "3" and "OPENBLAS_NUM_THREADS" not in os.environ
    assert not set(WORKER_MALLOC_ENV) & set(os.environ)


def test_a_failing_point_is_named() -> None:
    bad = ImpactPoint(load_bat("ash"), TRAD, 0.10, 22.0, 27.0, "coarse")  # in the grips
    with Runner(1) as runner, pytest.raises(ModelError, match="ash / traditional at 100 mm.*grips"):
        runner.run([POINTS[0], bad])


def test_a_failing_point_is_named_on_the_cluster(cluster) -> None:
    # the worker's error comes back through the results Dask fetches as runs end
    bad = ImpactPoint(load_bat("ash"), TRAD, 0.10, 22.0, 27.0, "coarse")
    with Runner(scheduler=cluster) as runner, \
            pytest.raises(ModelError, match="ash / traditional at 100 mm.*grips"):
        runner.run([bad])


def test_runs_hold_each_point_once_one_bat_each_largest_first() -> None:
    ash, alu = load_bat("ash"), load_bat("aluminum")
    pts = [ImpactPoint(b, TRAD, x * 1e-3, 22.0, 27.0, "default")
           for x in range(450, 801, 10) for b in (ash, alu, load_bat("ash"))]
    pts += [WallPoint(TRAD, 49.0, "coarse")]
    chunks = runs(pts, 2)
    assert sorted(i for c in chunks for i in c) == list(range(len(pts)))
    for c in chunks:
        # one model per run: a freshly loaded ash is the same bat as the first
        assert len({(type(pts[i]), getattr(pts[i], "bat", None)) for i in c}) == 1
        assert c == sorted(c)  # a run keeps the sweep's order
    # at most 1/12 of a worker's share, rounded up; largest first
    assert max(map(len, chunks)) == -(-len(pts) // (12 * 2))
    assert [len(c) for c in chunks] == sorted(map(len, chunks), reverse=True)


def test_runs_keep_the_points_of_one_modal_model_together() -> None:
    # A sweep at two swing speeds visits each location twice: both points of a location go
    # to one run, one after the other, so that the worker builds that modal model once.
    ash = load_bat("ash")
    grid = range(450, 801, 10)
    pts = [ImpactPoint(ash, TRAD, x * 1e-3, s, 27.0, "default") for s in (13.0, 31.0)
           for x in grid]
    chunks = runs(pts, 2)
    assert sorted(i for c in chunks for i in c) == list(range(len(pts)))
    where = {i: (k, c.index(i)) for k, c in enumerate(chunks) for i in c}
    n = len(grid)
    for i in range(n):
        (run_a, at_a), (run_b, at_b) = where[i], where[i + n]
        assert run_a == run_b and at_b == at_a + 1
    # no run over 1/12 of a worker's share (rounded up) when no model alone is larger
    assert max(map(len, chunks)) <= -(-len(pts) // (12 * 2))


def test_a_batch_ends_on_runs_of_one_modal_model() -> None:
    # Runs of three locations (six points) first; the last two workers' runs' worth of
    # points in runs of one location each, so that no worker waits a whole run for the
    # other at the end of the batch.
    ash = load_bat("ash")
    pts = [ImpactPoint(ash, TRAD, x * 1e-3, s, 27.0, "default") for s in (13.0, 31.0)
           for x in range(450, 801, 5)]
    chunks = runs(pts, 2)
    assert sorted(i for c in chunks for i in c) == list(range(len(pts)))
    locations = [len({pts[i].location_m for i in c}) for c in chunks]
    assert locations[0] == 3 and locations[-1] == 1
    size = -(-len(pts) // (12 * 2))
    singles = [c for c, n in zip(chunks, locations, strict=True) if n == 1]
    assert sum(map(len, singles)) >= 2 * size  # two workers' last runs' worth
    assert locations == sorted(locations, reverse=True)  # the short runs come last


def test_the_pool_starts_its_workers_without_holding_up_the_caller(monkeypatch) -> None:
    # Forking a worker waits for the fork server to load the solver (seconds): the pool's
    # constructor must return before that, and the first map must wait for it.
    import threading
    from concurrent.futures import Future

    from machine.studies import backends

    release = threading.Event()

    class SlowStart:
        """An executor whose submit blocks as a fork waiting for the fork server does."""

        def __init__(self, *args, **kwargs) -> None:
            self.submitted = 0

        def submit(self, fn, *args):
            assert release.wait(10.0)
            self.submitted += 1
            done: Future = Future()
            done.set_result(None)  # a started worker (its pid, in the real pool)
            return done

        def shutdown(self, *args, **kwargs) -> None:
            pass

    monkeypatch.setattr(backends, "ProcessPoolExecutor", SlowStart)
    pool = LocalPool(2)
    try:
        assert not pool._starting.done() and pool._pool.submitted == 0
        release.set()
        pool.wait_ready()
        assert pool._pool.submitted == 2
    finally:
        release.set()
        pool.close()
