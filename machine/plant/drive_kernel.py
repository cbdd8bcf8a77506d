"""The pneumatic drive's ODE and its fixed-step RK4 loop (numba, no Python in the time loop).

Two rigid bodies joined by the torque cell's torsional spring: upstream the piston, rod,
rack and pinion (position x along the rack, m, 0 at the home end), downstream the
fixture and bat (angle th, rad from home). Two chambers (cap A, rod B) with mass and
energy balances, a supply reservoir fed by a relieving regulator, a 5/3 valve whose
spool position s in [-1, 1] opens P->A, B->E (s > 0) or P->B, A->E (s < 0), end
cushions (throttle + check valve), seal friction and a hard stop at each stroke end.

State y (SI, pressures absolute): see the Y_* indices. The W_* entries integrate work
with the same RK4 stages as the motion, so the energy ledger closes to rounding.
Parameters p: see the P_* indices, filled by machine.plant.drive.

error_model="numpy": IEEE division without numba's check of every divisor for zero
(the check that raises ZeroDivisionError); in these kernels it cost a quarter of the time.
A run that does not divide by zero computes the same numbers either way. inline="always"
on the helpers: numba puts them into their callers before compiling, the same operations
in the same order at a quarter less time than calling them. deriv itself stays a call:
inlined five times a step it made the first compile 45 s instead of 5 s for 5 % more.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .iso6358 import flow, series

R_AIR = 287.05  # J/(kg K)
GAMMA = 1.4
CP = GAMMA * R_AIR / (GAMMA - 1.0)

# state
Y_X, Y_V, Y_TH, Y_W, Y_PA, Y_MA, Y_PB, Y_MB, Y_PR = range(9)
Y_W_AIR, Y_W_FRIC, Y_W_STOP, Y_W_CELL, Y_W_EXT, Y_M_LINE = range(9, 15)
N_STATE = 15

# parameters
(
    P_ACAP, P_AANN, P_AROD, P_STROKE, P_V0A, P_V0B, P_MUP, P_RPIN, P_IDN, P_KT, P_CT,
    P_CS, P_BS, P_CE, P_BE, P_BLAM, P_OVERLAP, P_CENTRE_EXH,
    P_PATM, P_TAMB, P_HA, P_VR, P_PLINE, P_CREG, P_BREG, P_BAND,
    P_FC0, P_FCP, P_FS_RATIO, P_VS, P_SIGMA, P_VEPS,
    P_LCUSH_A, P_LCUSH_B, P_CCUSH, P_KSTOP, P_CSTOP,
) = range(37)
N_PARAM = 37

# what deriv leaves in dy after the derivative, for the trace (dy holds N_DERIV)
D_TA, D_TB, D_TCELL, D_FAIR, D_FFRIC, D_FSTOP = range(N_STATE, N_STATE + 6)
N_DERIV = N_STATE + 6

# trace columns (one row per sub-step, at its end)
(
    C_X, C_V, C_TH, C_W, C_PA, C_PB, C_PR, C_TA, C_TB, C_TCELL, C_FAIR, C_FFRIC, C_FSTOP,
    C_SPOOL, C_ALPHA,
) = range(15)
N_TRACE = 15


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def spool_at(s0: float, target: float, rate: float, tau: float) -> float:
    """Spool position tau seconds after s0, moving toward target at rate (1/s)."""
    step = rate * tau
    if target > s0:
        return min(target, s0 + step)
    return max(target, s0 - step)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def friction(p: np.ndarray, v: float, pa: float, pb: float) -> float:
    """Seal friction force (N) opposing v: Stribeck + viscous, Coulomb part grows with pressure."""
    gauge_bar = max(0.0, 0.5 * (pa + pb) - p[P_PATM]) * 1e-5
    fc = p[P_FC0] + p[P_FCP] * gauge_bar
    fs = fc * p[P_FS_RATIO]
    q = v / p[P_VS]
    return (fc + (fs - fc) * math.exp(-q * q)) * math.tanh(v / p[P_VEPS]) + p[P_SIGMA] * v


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def stop_force(p: np.ndarray, x: float, v: float) -> float:
    """Force (N, along +x) of the hard stops at the stroke ends (spring-damper, no pull)."""
    if x < 0.0:
        return max(0.0, -p[P_KSTOP] * x - p[P_CSTOP] * v)
    over = x - p[P_STROKE]
    if over > 0.0:
        return min(0.0, -p[P_KSTOP] * over - p[P_CSTOP] * v)
    return 0.0


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def volumes(p: np.ndarray, x: float) -> tuple[float, float]:
    """Chamber volumes (m^3) A and B at rack position x (the stops' squeeze included)."""
    return p[P_V0A] + p[P_ACAP] * x, p[P_V0B] + p[P_AANN] * (p[P_STROKE] - x)


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def cell_torque(p: np.ndarray, y: np.ndarray) -> float:
    """Torque (N m) the torque cell passes from pinion to fixture: twist spring + damping."""
    r = p[P_RPIN]
    return p[P_KT] * (y[Y_X] / r - y[Y_TH]) + p[P_CT] * (y[Y_V] / r - y[Y_W])


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def air_force(p: np.ndarray, y: np.ndarray) -> float:
    """Net force (N, along +x) of the air on piston and rod, atmosphere on the rod's end."""
    return y[Y_PA] * p[P_ACAP] - y[Y_PB] * p[P_AANN] - p[P_PATM] * p[P_AROD]


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _port(c: float, b: float, bl: float, p_src: float, t_src: float, pc: float, tc: float,
          cushioned: bool, c_cush: float) -> tuple[float, float]:
    """Mass flow into a chamber from a source, and its enthalpy flow (W)."""
    m = flow(c, b, bl, p_src, t_src, pc, tc)
    if m < 0.0 and cushioned:
        # outflow passes the cushion throttle; inflow bypasses it through the check valve
        m = flow(series(c, c_cush), b, bl, p_src, t_src, pc, tc)
    h = CP * (t_src if m > 0.0 else tc) * m
    return m, h


@njit(cache=True, nogil=True, error_model="numpy")  # five calls a step: not inlined (see above)
def deriv(y: np.ndarray, p: np.ndarray, spool: float, t_ext: float, p_set: float,
          dy: np.ndarray) -> None:
    """Time derivative of the state y into dy[:N_STATE]; dy[N_STATE:] (D_*): what the
    trace shows of y, computed on the way."""
    x, v, w = y[Y_X], y[Y_V], y[Y_W]
    pa, ma, pb, mb, pr = y[Y_PA], y[Y_MA], y[Y_PB], y[Y_MB], y[Y_PR]
    patm, tamb = p[P_PATM], p[P_TAMB]
    va, vb = volumes(p, x)
    dva = p[P_ACAP] * v
    dvb = -p[P_AANN] * v
    ta = pa * va / (ma * R_AIR)
    tb = pb * vb / (mb * R_AIR)

    ov = p[P_OVERLAP]
    af = min(max((spool - ov) / (1.0 - ov), 0.0), 1.0)
    ar = min(max((-spool - ov) / (1.0 - ov), 0.0), 1.0)
    ac = p[P_CENTRE_EXH] * min(max(1.0 - abs(spool) / ov, 0.0), 1.0)
    bl = p[P_BLAM]
    cush_a = x < p[P_LCUSH_A]
    cush_b = x > p[P_STROKE] - p[P_LCUSH_B]
    cc = p[P_CCUSH]

    m_pa, h_pa = _port(p[P_CS] * af, p[P_BS], bl, pr, tamb, pa, ta, cush_a, cc)
    m_ea, h_ea = _port(p[P_CE] * (ar + ac), p[P_BE], bl, patm, tamb, pa, ta, cush_a, cc)
    m_pb, h_pb = _port(p[P_CS] * ar, p[P_BS], bl, pr, tamb, pb, tb, cush_b, cc)
    m_eb, h_eb = _port(p[P_CE] * (af + ac), p[P_BE], bl, patm, tamb, pb, tb, cush_b, cc)

    q_a = p[P_HA] * (tamb - ta)
    q_b = p[P_HA] * (tamb - tb)
    g1 = GAMMA - 1.0
    dy[Y_PA] = (g1 * (h_pa + h_ea) - GAMMA * pa * dva + g1 * q_a) / va
    dy[Y_MA] = m_pa + m_ea
    dy[Y_PB] = (g1 * (h_pb + h_eb) - GAMMA * pb * dvb + g1 * q_b) / vb

    dy[Y_MB] = m_pb + m_eb

    # relieving regulator: fills the reservoir below the setpoint, vents it above
    band = p[P_BAND]
    fill = min(max((p_set - pr) / band, 0.0), 1.0)
    vent = min(max((pr - p_set - band) / band, 0.0), 1.0)
    if fill == 0.0 and math.isfinite(pr):
        # fill * flow(...) for fill = 0 (the reservoir at or above its setpoint: about 70 %
        # of a session's sub-steps), without the flow: a zero signed as fill times the
        # flow, whose sign is + unless pr is above the line's (a finite pr: a finite flow)
        m_line = fill * (0.0 if p[P_PLINE] >= pr else -0.0)
    else:
        m_line = fill * flow(p[P_CREG], p[P_BREG], bl, p[P_PLINE], tamb, pr, tamb)
    if vent == 0.0 and pr == pr:
        # vent * flow(...) for vent = 0: a zero, signed as the flow (+ unless pr < patm)
        m_vent = vent * (0.0 if pr >= patm else -0.0)
    else:
        m_vent = vent * flow(p[P_CREG], p[P_BREG], bl, pr, tamb, patm, tamb)
    dy[Y_PR] = R_AIR * tamb * (m_line - m_vent - m_pa - m_pb) / p[P_VR]

    f_air = air_force(p, y)
    f_fric = friction(p, v, pa, pb)
    f_stop = stop_force(p, x, v)
    t_cell = cell_torque(p, y)
    r = p[P_RPIN]
    dy[Y_X] = v
    dy[Y_V] = (f_air - f_fric + f_stop - t_cell / r) / p[P_MUP]
    dy[Y_TH] = w
    dy[Y_W] = (t_cell + t_ext) / p[P_IDN]
    slip = v / r - w
    dy[Y_W_AIR] = f_air * v
    dy[Y_W_FRIC] = f_fric * v
    dy[Y_W_STOP] = -f_stop * v
    dy[Y_W_CELL] = p[P_CT] * slip * slip
    dy[Y_W_EXT] = t_ext * w
    dy[Y_M_LINE] = m_line
    dy[D_TA], dy[D_TB], dy[D_TCELL] = ta, tb, t_cell
    dy[D_FAIR], dy[D_FFRIC], dy[D_FSTOP] = f_air, f_fric, f_stop


@njit(cache=True, nogil=True, error_model="numpy")
def advance(y: np.ndarray, p: np.ndarray, dt: float, spool0: float, target: float,
            rate: float, t_ext: np.ndarray, p_set: float, trace: np.ndarray) -> float:
    """Advance y by len(t_ext) RK4 steps of dt (s); write one trace row per step.

    The spool moves toward `target` at `rate` (1/s) from `spool0`; t_ext holds the
    external torque on the bat (N m) for each step. Returns the final spool position.
    """
    n = t_ext.shape[0]
    k1 = np.empty(N_DERIV)
    k2 = np.empty(N_DERIV)
    k3 = np.empty(N_DERIV)
    k4 = np.empty(N_DERIV)
    tmp = np.empty(N_STATE)
    s = spool0
    te_k1 = math.nan  # k1 holds deriv(y, s, te_k1) of the current y (from _record), if not NaN
    for i in range(n):
        te = t_ext[i]
        s_mid = spool_at(s, target, rate, 0.5 * dt)
        s_end = spool_at(s, target, rate, dt)
        if te != te_k1:  # else the trace's derivative at the last step's end is this stage
            deriv(y, p, s, te, p_set, k1)
        for j in range(N_STATE):
            tmp[j] = y[j] + 0.5 * dt * k1[j]
        deriv(tmp, p, s_mid, te, p_set, k2)
        for j in range(N_STATE):
            tmp[j] = y[j] + 0.5 * dt * k2[j]
        deriv(tmp, p, s_mid, te, p_set, k3)
        for j in range(N_STATE):
            tmp[j] = y[j] + dt * k3[j]
        deriv(tmp, p, s_end, te, p_set, k4)
        for j in range(N_STATE):
            y[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        s = s_end
        _record(y, p, s, te, p_set, k1, trace, i)
        te_k1 = te
    return s


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _record(y: np.ndarray, p: np.ndarray, s: float, te: float, p_set: float,
            scratch: np.ndarray, trace: np.ndarray, i: int) -> None:
    """Write the observable quantities of state y into trace row i (scratch: N_DERIV)."""
    deriv(y, p, s, te, p_set, scratch)
    trace[i, C_X] = y[Y_X]
    trace[i, C_V] = y[Y_V]
    trace[i, C_TH] = y[Y_TH]
    trace[i, C_W] = y[Y_W]
    trace[i, C_PA] = y[Y_PA]
    trace[i, C_PB] = y[Y_PB]
    trace[i, C_PR] = y[Y_PR]
    trace[i, C_TA] = scratch[D_TA]  # deriv's, from the same y: the same arithmetic
    trace[i, C_TB] = scratch[D_TB]
    trace[i, C_TCELL] = scratch[D_TCELL]
    trace[i, C_FAIR] = scratch[D_FAIR]
    trace[i, C_FFRIC] = scratch[D_FFRIC]
    trace[i, C_FSTOP] = scratch[D_FSTOP]
    trace[i, C_SPOOL] = s
    trace[i, C_ALPHA] = scratch[Y_W]


@njit(cache=True, nogil=True, error_model="numpy")
def stop_arrivals(trace: np.ndarray, stroke: float, far: bool, home: bool,
                  out: np.ndarray) -> tuple[int, int, bool, bool]:
    """Sub-steps at which the rack comes onto a stop, from the trace's C_X column (m).

    far/home: whether the rack touched the far stop (x > stroke) or the home stop (x < 0)
    before the first sub-step. Writes the far arrivals' indices to out[:n_far], then the
    home arrivals' to out[n_far:n_far + n_home]; returns n_far, n_home and the contacts
    after the last sub-step.
    """
    n_far = 0
    for i in range(trace.shape[0]):
        touching = trace[i, C_X] > stroke
        if touching and not far:
            out[n_far] = i
            n_far += 1
        far = touching
    n_home = 0
    for i in range(trace.shape[0]):
        touching = trace[i, C_X] < 0.0
        if touching and not home:
            out[n_far + n_home] = i
            n_home += 1
        home = touching
    return n_far, n_home, far, home

