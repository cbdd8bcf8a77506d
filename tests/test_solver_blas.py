"""The solver's numbers do not depend on whether numpy was imported before it (solver/blas.py).

OpenBLAS reads its thread count when numpy loads: a script that imports numpy first runs
several threads, and the solver's products and eigen-solutions then differ in their last
bits from the CLI's unless the entry points hold BLAS to one thread.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from solver import blas

# A fresh interpreter each: this test process loaded numpy (pinned) long ago.
IMPACT_PROBE = """
import hashlib, json, sys
if {numpy_first}:
    import numpy
    import threadpoolctl
    threadpoolctl.threadpool_limits(2)  # the machine has 2 cores
# machine first, as the test run's own processes: it keys numba's cache by the solver's,
# machine's and plc's sources (solver/kernelcache.py), the folder tools/warm_kernels.py
# filled; the solver alone would key another, and compile every kernel again in here.
import machine
import solver
from solver import bat_impact, blas, load_ball, load_bat
before = blas.thread_counts()
r = bat_impact(load_bat("ash"), load_ball("traditional"), 0.7, 22.0, 27.0)
print(json.dumps({{"stress": hashlib.sha256(r.peak_stress_Pa.tobytes()).hexdigest(),
                  "hit": repr(r.hit_speed_m_s), "before": before,
                  "after": blas.thread_counts()}}))
"""

DECISION_PROBE = """
import json
if {numpy_first}:
    import numpy
import solver.blas as blas
print(json.dumps({{"limits": blas.must_limit(), "built": blas._controller.cache_info().currsize}}))
"""


def _unpinned_env(**given: str) -> dict[str, str]:
    """This process's environment without the BLAS thread variables, plus `given`."""
    return {k: v for k, v in os.environ.items() if k not in blas.THREAD_VARS} | given


def _probe(probe: str, numpy_first: bool, env: dict[str, str]) -> dict:
    done = subprocess.run([sys.executable, "-c", probe.format(numpy_first=numpy_first)],
                          capture_output=True, text=True, check=True, timeout=120, env=env)
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_an_impact_gives_the_same_bits_when_numpy_was_imported_first() -> None:
    # Without the hold, the two-thread run's peak stresses differ in their last bits.
    pinned = _probe(IMPACT_PROBE, False, _unpinned_env())
    loose = _probe(IMPACT_PROBE, True, _unpinned_env())
    if max(loose["before"]) < 2:
        pytest.skip("OpenBLAS runs one thread at most here (one core): nothing to hold")
    assert set(pinned["before"]) == {1}
    assert (loose["stress"], loose["hit"]) == (pinned["stress"], pinned["hit"])
    assert loose["after"] == loose["before"]  # the caller's own setting, given back


@pytest.mark.parametrize(("numpy_first", "given", "limits"), [
    (False, {}, False),  # the CLI, or a script importing the solver first: pinned at load
    (True, {}, True),  # numpy loaded with its default threads: held at run time
    (True, {"OPENBLAS_NUM_THREADS": "2"}, False),  # the user's own setting wins
])
def test_the_hold_is_decided_once_and_costs_nothing_where_pinned(numpy_first, given,
                                                                  limits) -> None:
    out = _probe(DECISION_PROBE, numpy_first, _unpinned_env(**given))
    if numpy_first and not given and not out["limits"] and (os.cpu_count() or 1) < 2:
        pytest.skip("OpenBLAS runs one thread here (one core): nothing to hold")
    assert out["limits"] is limits
    assert out["built"] == int(numpy_first and not given)  # no controller built where pinned


def test_nested_holds_restore_the_callers_limit_once(monkeypatch) -> None:
    # bat_impact inside a study task (one_thread) inside a caller's own limit.
    monkeypatch.setattr(blas, "must_limit", lambda: True)
    seen = []

    @blas.single_threaded
    def inner() -> None:
        seen.append(blas.thread_counts())

    with blas._controller().limit(limits=2):
        before = blas.thread_counts()
        with blas.one_thread():
            inner()
            seen.append(blas.thread_counts())  # still held after the inner call returns
        inner()
        assert blas.thread_counts() == before
    assert all(set(s) == {1} for s in seen) and len(seen) == 3
