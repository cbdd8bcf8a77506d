"""Compile the solver's numba kernels in this one process before the test workers start.

`make test` runs this first. Without it the two pytest workers and the processes their tests
start compile the kernels of a cold cache concurrently, and the cache keeps whichever copy
was written last. In a clean clone those copies were seen to differ: a later process
loaded an `element_update` whose results were 1-2 ulp from those of a fresh compile in a
single process (hit speed 34.34098502102508 against the golden 34.34098502102506), and the
golden session and the serial-against-pool comparison of a wall impact failed.
The two copies came from the same source, numba and CPU, and the cause is not known.
Compiled here, in the order a study worker compiles them, every test process loads the
same machine code. The golden short session then compiles the machine's kernels (plant,
devices, log), so that their compile time (a cold session's first minute) does not fall
inside the tests that time a session or interrupt it.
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
