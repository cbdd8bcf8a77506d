"""BLAS held to one thread while the solver computes, whatever the process's environment says.

The solver's linear algebra (the response's products, numpy's eig and inv of its damped
modes, scipy's dense eigh) may differ in its last bits between one and several OpenBLAS
threads, and batrig gives the same numbers for the same inputs only on one. solver/__init__
defaults OPENBLAS/OMP/MKL_NUM_THREADS to 1 (pin_environment), but OpenBLAS reads them only
when it loads: a script that imported numpy before the solver, or a lab's `dask worker`
started without a nanny, runs several threads whatever batrig sets later. threadpoolctl
limits the loaded BLAS and OpenMP libraries at run time instead.

The solver's entry points (@single_threaded) hold them to one thread for the call only in
such a process: one that had loaded numpy before the solver, whose environment named no
thread count, and where a library ran several threads at the first entry (decided once).
A thread count the user set in the environment before importing the solver is theirs and
is never overridden (their numbers may then differ in the last bits from a pinned run's);
so is one they set with threadpoolctl in a process that loaded the solver first. The study
backends hold every task to one thread (one_thread) whatever the environment says.
"""

from __future__ import annotations

import contextlib
import functools
import os
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any, ParamSpec, TypeVar

THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

# What pin_environment found: the user named a thread count; numpy (with its OpenBLAS) had
# loaded before the default could pin it. Until it runs, assume the worst: check.
_given = False
_loaded_first = True


def pin_environment() -> None:
    """Default the BLAS thread variables to 1 (a user's own setting wins), noting what was.

    Called by solver/__init__ before the solver imports numpy: only a library that loads
    after this reads it.
    """
    global _given, _loaded_first
    _given = any(v in os.environ for v in THREAD_VARS)
    _loaded_first = "numpy" in sys.modules
    for var in THREAD_VARS:
        os.environ.setdefault(var, "1")


@functools.cache
def _controller() -> Any:
    """This process's threadpoolctl controller, or None without threadpoolctl.

    Built once a process (finding the libraries costs ~4-7 ms; a hold with it, ~10 us) and
    after numpy and scipy are loaded: the solver is imported before any task calls this.
    """
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:
        return None
    import scipy.linalg  # noqa: F401 - its BLAS must be loaded to be found

    return ThreadpoolController()


def can_limit() -> bool:
    """True if this process can hold its BLAS to one thread at run time (threadpoolctl)."""
    return _controller() is not None


def thread_counts() -> list[int]:
    """The thread count of each BLAS/OpenMP library loaded here ([] without threadpoolctl)."""
    c = _controller()
    return [] if c is None else [int(i["num_threads"]) for i in c.info()]


# The limit is the process's (a library has one thread count), not a thread's: the first
# block to enter sets it and the last to leave restores it, so a nested block costs no
# limit and two threads of one worker do not restore each other's. Only the libraries on
# several threads are set, each directly (ThreadpoolController.limit reads every library's
# info first: 12 us a hold here, against 7).
_lock = threading.Lock()
_depth = 0
_restore: list[tuple[Any, int]] = []


@contextlib.contextmanager
def one_thread() -> Iterator[bool]:
    """The block with every loaded BLAS/OpenMP library on one thread; yields False (and
    limits nothing) without threadpoolctl."""
    global _depth, _restore
    c = _controller()
    if c is None:
        yield False
        return
    with _lock:
        if _depth == 0:
            _restore = [(lib, n) for lib in c.lib_controllers
                        if (n := lib.num_threads) is not None and n > 1]
            for lib, _ in _restore:
                lib.set_num_threads(1)
        _depth += 1
    try:
        yield True
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0:
                for lib, n in _restore:
                    lib.set_num_threads(n)
                _restore = []


@functools.cache
def must_limit() -> bool:
    """True if the solver's entry points must hold BLAS to one thread in this process.

    Decided once a process, at its first entry: only where numpy loaded before the solver
    pinned the environment, the user named no thread count, and a library runs several
    threads. Elsewhere (the CLI, a script that imports the solver first) no controller is
    built.
    """
    if _given or not _loaded_first:
        return False
    return max(thread_counts(), default=1) > 1


P = ParamSpec("P")
R = TypeVar("R")


def single_threaded(fn: Callable[P, R]) -> Callable[P, R]:
    """fn with BLAS held to one thread for the call where this process needs it (must_limit)."""

    @functools.wraps(fn)
    def call(*args: P.args, **kwargs: P.kwargs) -> R:
        if not must_limit():
            return fn(*args, **kwargs)
        with one_thread():
            return fn(*args, **kwargs)

    return call
