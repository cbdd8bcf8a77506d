"""Time loop of the ball impact: central difference, penalty contact, exact modal target.

One njit call runs the whole impact. Per step n (x^n, v^(n-1/2), target at t^(n-1/2)):
1. element forces at x^n (ballfe_element.element_update, then element_scatter);
2. the target's contact-point displacement w^n, extrapolated half a step with F^(n-1);
3. penalty contact of the ball's surface nodes with the plane z = w^n: F^n >= 0;
4. end check (no contact, ball receded, separating), else
5. v^(n+1/2) = v^(n-1/2) + dt_avg a^n, x^(n+1) = x^n + dt v^(n+1/2), and the modal target
   advanced exactly from t^(n-1/2) to t^(n+1/2) under the constant force F^n. The ball and
   the target take the same impulse F^n dt_avg, so momentum is conserved to round-off.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .ballfe_element import FAST, element_scatter, element_update

# Indices into the control vector `ctl` (float64).
C_DT0 = 0  # largest (initial) time step (s)
C_TSSFAC = 1  # time-step safety factor on the elements' stable step (-)
C_T_MAX = 2  # give up after this time (s)
C_RECEDE = 3  # the ball's centre must recede this far (m) from its last-contact distance
C_QUIET = 4  # ... and no contact for this many steps, before the run ends
N_CTL = 5

# Indices into the result vector `info` (float64).
I_STATUS = 0  # 0 ended, 1 degenerate element, 2 time limit, 3 not finite, 4 never touched
I_STEPS = 1
I_TIME = 2  # time at the end or at the failure (s)
I_ELEMENT = 3  # the degenerate element
I_T_FIRST = 4  # first step with contact force (s), -1 if none
I_T_LAST = 5  # last step with contact force (s)
I_PEAK = 6  # peak contact force (N)
I_SAMPLES = 7  # number of samples written to the output buffers
I_W_VISC = 8  # dissipated by the Maxwell arms (J, whole ball)
I_W_BULK = 9  # dissipated by bulk viscosity (J)
I_W_HG = 10  # work done against hourglass forces (J)
I_E_CONTACT = 11  # penalty energy stored at the end (J)
I_DT_MIN = 12  # smallest step used (s)
I_STRIDE = 13  # steps between output samples at the end
I_W_DAMP = 14  # dissipated by the target's modal damping (J)
N_INFO = 15

TWO_PI = 2.0 * math.pi
# The step drops (to 0.95 of the limit) only when the elements' limit falls below it by more
# than this fraction. In flight the ball only translates, and the limit there is the one
# the first step was set from (dt0) to round-off, above or below it at random: with the bare
# test limit < dt that round-off cut the step by 5 % at a random step of the flight. 1e-9 is
# 1e6 above that round-off, and 1e-9 of a step over the limit is nothing against the
# stability margin the limit keeps (the default 0.85 estimates is at most 0.76 of the true
# critical step, deformed meshes included: see ballfe.CRITICAL_OVER_ESTIMATE).
STEP_SLACK = 1e-9


@numba.njit(cache=True, nogil=True, fastmath=FAST)
def modal_coefficients(
    omega: np.ndarray, zeta: np.ndarray, h: float, c: np.ndarray, s: np.ndarray,
    c2: np.ndarray, c22: np.ndarray, k21: np.ndarray
) -> None:
    """Exact step coefficients of q'' + 2 zeta w q' + w^2 q = g over a step h (s).

    q_new = c q + s q' + c2 g, q'_new = k21 q + c22 q' + s g. Undamped: c = c22 = cos(w h),
    s = sin(w h)/w, c2 = (1 - cos(w h))/w^2, k21 = -w^2 s. Damped (zeta > 0), with
    sigma = zeta w, w_d = w sqrt(1 - zeta^2), e = exp(-sigma h): c = e (cos + sigma/w_d sin),
    c22 = e (cos - sigma/w_d sin), s = e sin/w_d, c2 = (1 - c)/w^2, k21 = -w^2 s.
    """
    for k in range(omega.shape[0]):
        wk = omega[k]
        x = wk * h
        if zeta[k] > 0.0:
            sigma = zeta[k] * wk
            wd = wk * math.sqrt(1.0 - zeta[k] * zeta[k])
            e = math.exp(-sigma * h)
            cd = math.cos(wd * h)
            sd = math.sin(wd * h)
            c[k] = e * (cd + sigma / wd * sd)
            c22[k] = e * (cd - sigma / wd * sd)
            s[k] = e * sd / wd
            c2[k] = (1.0 - c[k]) / (wk * wk)
        elif x < 1e-4:
            # Series: the closed forms lose everything to cancellation for rigid modes.
            x2 = x * x
            c[k] = 1.0 - 0.5 * x2
            s[k] = h * (1.0 - x2 / 6.0)
            c2[k] = 0.5 * h * h * (1.0 - x2 / 12.0)
            c22[k] = c[k]
        else:
            # One sin and one cos of the half angle give all three (sin x = 2 sin cos of
            # x/2, cos x = 1 - 2 sin^2 x/2): two libm calls instead of three.
            sh = math.sin(0.5 * x)
            chh = math.cos(0.5 * x)
            c[k] = 1.0 - 2.0 * sh * sh
            s[k] = 2.0 * sh * chh / wk
            c2[k] = 2.0 * sh * sh / (wk * wk)
            c22[k] = c[k]
        k21[k] = -wk * wk * s[k]


@numba.njit(cache=True, nogil=True, fastmath=FAST)
def modal_advance(
    omega: np.ndarray,
    phi: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    force: float,
    c: np.ndarray,
    s: np.ndarray,
    c2: np.ndarray,
    c22: np.ndarray,
    k21: np.ndarray,
    q_out: np.ndarray,
    qd_out: np.ndarray,
) -> tuple[float, float]:
    """Exact step of q'' + 2 zeta w q' + w^2 q = -phi F for constant F (N); returns (w, w')."""
    w = 0.0
    wd = 0.0
    for k in range(omega.shape[0]):
        g = -phi[k] * force
        qn = q[k] * c[k] + qd[k] * s[k] + g * c2[k]
        qdn = k21[k] * q[k] + c22[k] * qd[k] + g * s[k]
        q_out[k] = qn
        qd_out[k] = qdn
        w += phi[k] * qn
        wd += phi[k] * qdn
    return w, wd


@numba.njit(cache=True, nogil=True, fastmath=FAST)
def damped_energy(omega: np.ndarray, zeta: np.ndarray, phi: np.ndarray, q: np.ndarray,
                  qd: np.ndarray, force: float) -> float:
    """Sum over damped modes of their energy minus the force's potential g q (J).

    Over a step of constant force F the force does work g (q_new - q_old) on a mode, so
    the damping dissipated (this before) - (this after).
    """
    out = 0.0
    for k in range(omega.shape[0]):
        if zeta[k] > 0.0:
            g = -phi[k] * force
            out += 0.5 * qd[k] * qd[k] + 0.5 * omega[k] * omega[k] * q[k] * q[k] - g * q[k]
    return out


@numba.njit(cache=True, nogil=True, fastmath=FAST)
def penalty_contact(
    xz: np.ndarray, surf: np.ndarray, kpen: np.ndarray, w: float, fz: np.ndarray
) -> tuple[float, float]:
    """Add node-on-plane penalty forces (+z, into fz) for surface nodes below z = w (m).

    Returns (total force over the whole ring, N; stored penalty energy, J).
    """
    total = 0.0
    energy = 0.0
    for i in range(surf.shape[0]):
        a = surf[i]
        pen = w - xz[a]
        if pen > 0.0:
            force = kpen[i] * pen
            fz[a] += force
            total += force
            energy += 0.5 * force * pen
    return TWO_PI * total, TWO_PI * energy


@numba.njit(cache=True, nogil=True, fastmath=FAST)
def _record(
    step: int,
    stride: int,
    count: int,
    t: float,
    force: float,
    vcom: float,
    w: float,
    t_out: np.ndarray,
    f_out: np.ndarray,
    v_out: np.ndarray,
    w_out: np.ndarray,
) -> tuple[int, int]:
    """Store one sample every `stride` steps; halve the buffer when it fills. (count, stride)."""
    if step % stride != 0:
        return count, stride
    if count == t_out.shape[0]:
        half = count // 2
        for i in range(half):
            t_out[i] = t_out[2 * i]
            f_out[i] = f_out[2 * i]
            v_out[i] = v_out[2 * i]
            w_out[i] = w_out[2 * i]
        count = half
        stride *= 2
        if step % stride != 0:
            return count, stride
    t_out[count] = t
    f_out[count] = force
    v_out[count] = vcom
    w_out[count] = w
    return count + 1, stride


@numba.njit(cache=True, nogil=True, fastmath=FAST)
def run_impact(
    x: np.ndarray,
    v: np.ndarray,
    mass: np.ndarray,
    on_axis: np.ndarray,
    conn: np.ndarray,
    runs: np.ndarray,
    slots: np.ndarray,
    ref: np.ndarray,
    state: np.ndarray,
    par: np.ndarray,
    geo: np.ndarray,
    out: np.ndarray,
    n_elements: int,
    surf: np.ndarray,
    kpen: np.ndarray,
    omega: np.ndarray,
    zeta: np.ndarray,
    phi: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    ctl: np.ndarray,
    t_out: np.ndarray,
    f_out: np.ndarray,
    v_out: np.ndarray,
    w_out: np.ndarray,
    info: np.ndarray,
) -> None:
    """Run one impact to its end; all state arrays are updated in place.

    x, v: (nn, 2) start coordinates (m) and velocities (m/s); at the end x^n and v^n.
    mass: (nn,) kg/rad; on_axis: (nn,) bool, r fixed there. conn, ref, state, par, geo,
    out, runs: as element_update (chunked, ballfe_element.chunked), n_elements of them real;
    slots: ballfe_element.node_slots of the connectivity, for element_scatter.
    surf: (ns,) int32 surface nodes; kpen: (ns,) penalty stiffness (N/m/rad). omega, zeta,
    phi, q, qd: (nm,) target modes (target.ModalTarget); q, qd hold the state at the end.
    ctl: (N_CTL,). t_out, f_out, v_out, w_out: (nbuf,) samples of time (s), contact force
    (N), ball centre-of-mass velocity (m/s), surface displacement (m).
    info: (N_INFO,) results (indices I_*).
    """
    nn = x.shape[0]
    nm = omega.shape[0]
    # Node arrays as struct-of-arrays (element_update's gather reads them); copied back at
    # the end. All scratch is allocated here, once: no allocation per step.
    xr = np.ascontiguousarray(x[:, 0])
    xz = np.ascontiguousarray(x[:, 1])
    vr = np.ascontiguousarray(v[:, 0])
    vz = np.ascontiguousarray(v[:, 1])
    f = np.zeros((2, nn))
    # 1/m, and 0 where r is held (the axis): a product per node and no branch.
    inv_mr = np.empty(nn)
    inv_mz = np.empty(nn)
    for a in range(nn):
        inv_mz[a] = 1.0 / mass[a]
        inv_mr[a] = 0.0 if on_axis[a] else inv_mz[a]
    # element_update's ledger powers read the forces of the step before from out (and the
    # scatter's unused slots its O_ZERO row, which nothing writes).
    out[:, :] = 0.0
    ch = np.empty(nm)
    sh = np.empty(nm)
    c2h = np.empty(nm)
    c22h = np.empty(nm)
    k21h = np.empty(nm)
    cf = np.empty(nm)
    sf = np.empty(nm)
    c2f = np.empty(nm)
    c22f = np.empty(nm)
    k21f = np.empty(nm)
    damped = False
    for k in range(nm):
        if zeta[k] > 0.0:
            damped = True
    w_damp = 0.0
    qn = np.empty(nm)
    qdn = np.empty(nm)
    m_total = mass.sum()
    dt0 = ctl[C_DT0]
    tssfac = ctl[C_TSSFAC]
    dt = dt0
    dt_prev = 0.0
    h_last = -1.0
    avg_last = -1.0
    t = 0.0
    force_prev = 0.0
    w_visc = 0.0
    w_bulk = 0.0
    w_hg = 0.0
    new_hg = 0.0  # F^n's powers at v^(n-1/2), and that step's dt_avg, for the next step
    new_q = 0.0
    avg_booked = 0.0
    dt_used = dt0
    count = 0
    stride = 1
    t_first = -1.0
    t_last = -1.0
    peak = 0.0
    gap_at_contact = 0.0
    quiet = 0
    status = 2
    step = 0
    e_contact = 0.0
    while True:
        prev_hg, prev_q = new_hg, new_q
        new_hg, new_q, old_hg, old_q = element_update(xr, xz, vr, vz, dt_prev, conn, runs, ref,
                                                      state, par, geo, out, n_elements)
        bad, dt_stable, visc = element_scatter(n_elements, slots, out, f)
        if bad >= 0:
            status = 1
            info[I_ELEMENT] = bad
            break
        w_visc += TWO_PI * visc
        # The last step's hourglass and bulk work: its forces at the mean of the velocities
        # before and after it (0 before the first step).
        w_hg -= TWO_PI * 0.5 * (prev_hg + old_hg) * avg_booked
        w_bulk -= TWO_PI * 0.5 * (prev_q + old_q) * avg_booked

        # Step down at once when the mesh gets stiffer; creep back up when it relaxes.
        # "Stiffer" means the limit below dt by more than STEP_SLACK: see STEP_SLACK.
        limit = tssfac * dt_stable
        if limit < dt * (1.0 - STEP_SLACK):
            dt = 0.95 * limit
        elif dt < dt0 and limit > 1.2 * dt:
            dt = min(dt0, 1.05 * dt)
        if dt < dt_used:
            dt_used = dt

        if 0.5 * dt_prev != h_last:
            h_last = 0.5 * dt_prev
            modal_coefficients(omega, zeta, h_last, ch, sh, c2h, c22h, k21h)
        w, wd = modal_advance(omega, phi, q, qd, force_prev, ch, sh, c2h, c22h, k21h, qn, qdn)
        force, e_contact = penalty_contact(xz, surf, kpen, w, f[1])
        if force > peak:
            peak = force

        # Accelerations, momentum at v^n and centre of mass.
        mom = 0.0
        zm = 0.0
        for a in range(nn):
            f[0, a] *= inv_mr[a]
            az = f[1, a] * inv_mz[a]
            f[1, a] = az
            mom += mass[a] * (vz[a] + 0.5 * dt_prev * az)
            zm += mass[a] * xz[a]
        vcom = mom / m_total
        zcom = zm / m_total
        if not (math.isfinite(vcom) and math.isfinite(force) and math.isfinite(zcom)):
            status = 3
            break
        count, stride = _record(step, stride, count, t, force, vcom, w, t_out, f_out, v_out, w_out)

        if force > 0.0:
            if t_first < 0.0:
                t_first = t
            t_last = t
            gap_at_contact = zcom - w
            quiet = 0
        elif t_first >= 0.0:
            quiet += 1
            if (
                quiet >= ctl[C_QUIET]
                and zcom - w - gap_at_contact >= ctl[C_RECEDE]
                and vcom - wd > 0.0
            ):
                status = 0
                break
        if t >= ctl[C_T_MAX]:
            status = 2 if t_first >= 0.0 else 4
            break

        dt_avg = 0.5 * (dt_prev + dt)
        for a in range(nn):
            vr[a] += dt_avg * f[0, a]
            vz[a] += dt_avg * f[1, a]
            xr[a] += dt * vr[a]
            xz[a] += dt * vz[a]
        avg_booked = dt_avg
        if dt_avg != avg_last:
            avg_last = dt_avg
            modal_coefficients(omega, zeta, dt_avg, cf, sf, c2f, c22f, k21f)
        if damped:
            w_damp += damped_energy(omega, zeta, phi, q, qd, force)
        modal_advance(omega, phi, q, qd, force, cf, sf, c2f, c22f, k21f, q, qd)
        if damped:
            w_damp -= damped_energy(omega, zeta, phi, q, qd, force)
        force_prev = force
        t += dt
        dt_prev = dt
        step += 1

    if status == 0:
        # End state at t^n: v^n, and the target (no force for `quiet` steps: exact).
        for a in range(nn):
            vr[a] += 0.5 * dt_prev * f[0, a]
            vz[a] += 0.5 * dt_prev * f[1, a]
        for k in range(nm):
            q[k] = qn[k]
            qd[k] = qdn[k]
        if count < t_out.shape[0] and (count == 0 or t_out[count - 1] < t):
            t_out[count] = t
            f_out[count] = 0.0
            v_out[count] = vcom
            w_out[count] = w
            count += 1
    for a in range(nn):
        x[a, 0] = xr[a]
        x[a, 1] = xz[a]
        v[a, 0] = vr[a]
        v[a, 1] = vz[a]
    info[I_STATUS] = status
    info[I_STEPS] = step
    info[I_TIME] = t
    info[I_T_FIRST] = t_first
    info[I_T_LAST] = t_last
    info[I_PEAK] = peak
    info[I_SAMPLES] = count
    info[I_W_VISC] = w_visc
    info[I_W_BULK] = w_bulk
    info[I_W_HG] = w_hg
    info[I_E_CONTACT] = e_contact
    info[I_W_DAMP] = w_damp
    info[I_DT_MIN] = dt_used
    info[I_STRIDE] = stride
