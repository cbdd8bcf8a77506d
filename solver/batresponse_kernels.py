"""Numba kernels: a bat's modal response under a sampled contact force, in one pass (the
pinned bat) or as a history of complex modal coordinates (the grip's coupled system)."""

from __future__ import annotations

import numba
import numpy as np

from .ballfe_element import FAST
from .ballfe_kernels import modal_advance, modal_coefficients

# Coefficients made for a spacing h serve spacings within this fraction of it: the phase
# then drifts by under 1e-12 rad a step, 1e-9 over the ~1000 samples of a response.
H_REUSE = 1e-12


@numba.njit(cache=True, nogil=True)
def complex_mode_history(
    lam: np.ndarray,
    b: np.ndarray,
    z0: np.ndarray,
    t: np.ndarray,
    force: np.ndarray,
    z_out: np.ndarray,
) -> None:
    """Fill z_out (nt, n) with z' = lam z + b F, F held at each step's mean: exact steps."""
    n = lam.shape[0]
    for k in range(n):
        z_out[0, k] = z0[k]
    for i in range(1, t.shape[0]):
        h = t[i] - t[i - 1]
        f = 0.5 * (force[i - 1] + force[i])
        for k in range(n):
            e = np.exp(lam[k] * h)
            z_out[i, k] = e * z_out[i - 1, k] + (e - 1.0) / lam[k] * b[k] * f


# Samples per block of the stress products: the block's modal states (BLOCK x modes) and
# stresses (BLOCK x nodes) stay in the second-level cache, and each block is one matrix
# product (BLAS, at this core's peak), instead of a whole history of stress written to
# memory and read back. Blocks of 16-128 measured within 20 % of each other; 128 fastest.
BLOCK = 128


@numba.njit(cache=True, nogil=True, fastmath=FAST)
def _peak_block(qb: np.ndarray, rows: int, per_q_t: np.ndarray, hb: np.ndarray,
                peak: np.ndarray) -> None:
    """peak = max(peak, |qb per_q_t|) over the first `rows` rows of the block."""
    np.dot(qb, per_q_t, hb)
    for r in range(rows):
        for j in range(peak.shape[0]):
            v = abs(hb[r, j])
            if v > peak[j]:
                peak[j] = v


@numba.njit(cache=True, nogil=True, fastmath=FAST)
def pinned_response(
    omega: np.ndarray,
    zeta: np.ndarray,
    phi: np.ndarray,
    q0: np.ndarray,
    qd0: np.ndarray,
    t: np.ndarray,
    force: np.ndarray,
    pivot_q: np.ndarray,
    pivot_qdd: np.ndarray,
    stress_t: np.ndarray,
    core_t: np.ndarray,
    with_core: bool,
    reaction: np.ndarray,
    peak: np.ndarray,
    peak_core: np.ndarray,
    q_end: np.ndarray,
    qd_end: np.ndarray,
) -> tuple[float, float, float]:
    """The pinned bat's response to force samples F (N) at times t (s), in one pass.

    Between samples the force is held at the mean of the two ends (midpoint rule), and
    the modes are advanced exactly for that constant force; the step's coefficients are
    reused while the sample spacing stays within H_REUSE of the one they were made for
    (the spacing of uniform samples varies in its last bits). At each sample the pivot
    reaction K u + M u'' (N) goes into reaction (nt,),
    and each node's outer-fibre stress (stress_t: (modes, nodes), Pa per q) into its
    running peak |sigma| (peak, (nodes,)), the core's too when with_core (core_t,
    peak_core). q_end, qd_end: the state at the last sample. Returns the ball's work on
    the bat, -sum F dw with F held at each step's mean (J), the energy the modal damping
    2 zeta omega (q')^2 dissipated, by the trapezoidal rule (J), and the largest |reaction|
    (N; NaN if a sample is, as np.max gives it).
    """
    nm = omega.shape[0]
    nt = t.shape[0]
    c = np.empty(nm)
    s = np.empty(nm)
    c2 = np.empty(nm)
    c22 = np.empty(nm)
    k21 = np.empty(nm)
    q = q0.copy()
    qd = qd0.copy()
    qn = np.empty(nm)
    qdn = np.empty(nm)
    stiff = np.empty(nm)  # omega^2 and 2 zeta omega, as qdd = -omega^2 q - 2 zeta omega q'
    damp = np.empty(nm)
    damped = False
    for k in range(nm):
        stiff[k] = omega[k] * omega[k]
        damp[k] = 2.0 * (zeta[k] * omega[k])
        damped = damped or zeta[k] > 0.0
    qb = np.zeros((BLOCK, nm))
    hb = np.empty((BLOCK, stress_t.shape[1]))
    peak[:] = 0.0
    peak_core[:] = 0.0
    w_prev = 0.0
    rate_prev = 0.0
    for k in range(nm):
        w_prev += q[k] * phi[k]
        rate_prev += damp[k] * qd[k] * qd[k]
    work = 0.0
    structural = 0.0
    r_peak = 0.0
    h_made = -1.0
    rows = 0
    for i in range(nt):
        if i > 0:
            h = t[i] - t[i - 1]
            if abs(h - h_made) > H_REUSE * h:
                h_made = h
                modal_coefficients(omega, zeta, h, c, s, c2, c22, k21)
            f_mean = 0.5 * (force[i - 1] + force[i])
            w, _ = modal_advance(omega, phi, q, qd, f_mean, c, s, c2, c22, k21, qn, qdn)
            # Copied back rather than the arrays swapped: rebinding array variables costs
            # reference counting (atomic operations) at every sample.
            for k in range(nm):
                q[k] = qn[k]
                qd[k] = qdn[k]
            work -= f_mean * (w - w_prev)
            w_prev = w
            if damped:
                rate = 0.0
                for k in range(nm):
                    rate += damp[k] * qd[k] * qd[k]
                structural += 0.5 * (rate + rate_prev) * h
                rate_prev = rate
        r = 0.0
        f = force[i]
        for k in range(nm):
            qdd = (-stiff[k] * q[k] - damp[k] * qd[k]) - f * phi[k]
            r += q[k] * pivot_q[k] + qdd * pivot_qdd[k]
        reaction[i] = r
        a = abs(r)
        if (a > r_peak or a != a) and r_peak == r_peak:  # a NaN, once seen, stays
            r_peak = a
        for k in range(nm):
            qb[rows, k] = q[k]
        rows += 1
        if rows == BLOCK or i == nt - 1:
            # A last, partial block's stale rows are not read (and were peaked before).
            _peak_block(qb, rows, stress_t, hb, peak)
            if with_core:
                _peak_block(qb, rows, core_t, hb, peak_core)
            rows = 0
    for k in range(nm):
        q_end[k] = q[k]
        qd_end[k] = qd[k]
    return work, structural, r_peak
