"""Numba kernel: one quiet plant advance (no spool move due, no impact torque, no ball between
the wheels) in one call: the drive's sub-steps, its stop arrivals, the wheels' sub-steps.

Most of a session's milliseconds are like that (the bat at rest or swinging freely, the
wheels spinning up or holding speed). Three kernel calls and their Python around them cost
as much as the drive's arithmetic; here they are one call running the same kernels
(drive_kernel.advance, drive_kernel.stop_arrivals, pitcher_kernel.advance) in the same order
on the same arrays, so every number is the same to the bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import drive_kernel as dk
from . import pitcher_kernel as pk


@njit(cache=True, nogil=True, error_model="numpy")
def advance_quiet(y: np.ndarray, p: np.ndarray, dt: float, spool: float, target: float,
                  rate: float, p_set: float, stroke: float, far: bool, home: bool,
                  onto: np.ndarray, wy: np.ndarray, wp: np.ndarray, w1_set: float,
                  w2_set: float, enable: bool, t0_ns: int, dt_ns: int, times: np.ndarray,
                  rows: np.ndarray, wrows: np.ndarray) -> tuple[float, int, int, bool, bool]:
    """drive_kernel.advance over n = len(times) sub-steps of dt (s, dt_ns ns) without
    external torque, then drive_kernel.stop_arrivals of its trace (stroke m, far/home
    contacts before, arrivals into onto), then pitcher_kernel.advance of the wheels (state
    wy, parameters wp, no ball) over as many sub-steps. Writes the sub-steps' end times (ns
    after t0_ns) into times (n,) int64 and the drive's and the wheels' traces into rows
    (n, drive_kernel.N_TRACE) and wrows (n, pitcher_kernel.N_TRACE), every entry; returns
    the final spool position and what stop_arrivals returns (n_far, n_home, far, home).
    The caller hands in the arrays: three arrays made and returned here cost ~2 us a
    call, more than the Python that makes room for them (Plant._trace_room). Numba checks
    no index: arrays of other shapes (onto: at least 2 n) are refused here, not written
    past."""
    n = times.shape[0]
    if (rows.shape[0] != n or rows.shape[1] != dk.N_TRACE or wrows.shape[0] != n
            or wrows.shape[1] != pk.N_TRACE or onto.shape[0] < 2 * n):
        raise ValueError("advance_quiet: rows (n, drive N_TRACE), wrows (n, pitcher N_TRACE) "
                         "and onto (>= 2 n) for n = len(times)")
    for i in range(n):
        times[i] = t0_ns + (i + 1) * dt_ns  # substeps.step_offsets, added to t0_ns
    s = dk.advance(y, p, dt, spool, target, rate, np.zeros(n), p_set, rows)
    n_far, n_home, far, home = dk.stop_arrivals(rows, stroke, far, home, onto)
    pk.advance(wy, wp, dt, n, w1_set, w2_set, enable, False, wrows)
    return s, n_far, n_home, far, home
