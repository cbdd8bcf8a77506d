"""Compile the project's numba kernels in this one process before the test workers start.

`make test` runs this first, so that the two pytest workers and the processes their tests
start load compiled kernels instead of each compiling its own copy of a cold cache: the
compiles are paid once, and the golden short session compiles the machine's kernels
(plant, devices, log) so that their compile time (a cold session's first minute) does not
fall inside the tests that time a session or interrupt it.

It was added for a second reason, now removed at its source: in a clean clone one process
loaded an `element_update` whose impacts were 1-2 ulp off a fresh compile's. That copy had
been compiled by a process that had loaded the Maxwell helpers it calls from the cache
(solver/viscoelastic.py, CALLEES_UNCACHED: they are no longer cached);
tests/test_solver_kernelcache.py reproduces it.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from regen_golden import run_short_session  # tools/ is this script's folder

import machine.studies.warmup  # noqa: F401 - one coarse bat impact: every study kernel
from solver.ball import load_ball
from solver.wall import wall_impact

if __name__ == "__main__":
    wall_impact(load_ball("synthetic"), 49.0, mesh="coarse")
    with tempfile.TemporaryDirectory() as tmp:
        run_short_session(Path(tmp))
