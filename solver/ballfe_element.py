"""Element kernel of the ball: 1-point axisymmetric quads, finite-strain viscoelastic, FB hourglass.

Total Lagrangian, per radian of revolution. Each quad has one deformation gradient, the mean
F over the element from the reference shape-function gradients b0 at its centre, plus the hoop
stretch F_tt = r_c / R_c (node-averaged radii). The nodal forces are the exact gradient of the
discrete stored energy V0 W(F), so the scheme conserves energy up to time integration and is
objective without any stress rotation. The energy per reference volume is

    W = K (ln J)^2 / 2 + Ginf (tr Cbar - 3) / 2 + (G0 - Ginf) h:h,     Cbar = J^(-2/3) C,

a neo-Hookean relaxed part, elastic bulk response (p = -K ln J), and one Maxwell arm whose
spring strain h = Cbar/2 - V (V the dashpot's strain) obeys dh/dt = d(Cbar/2)/dt - beta h. That
is the Herrmann-Peterson recursion (viscoelastic.py) on the isochoric Green strain; at small
strain it is exactly s = 2 int G(t - tau) de/dtau dtau with G(t) of Eq 1. (A hypoelastic
Jaumann-rate version was tried first: in the synthetic ball at 49 m/s shear reached gamma ~ 2,
past the Jaumann model's peak shear stress G sin(gamma), and the ball localised and folded.)
Bulk viscosity q = rho L (C_q L tr(D)^2 - C_l c tr(D)) acts in compression only; Flanagan-
Belytschko hourglass forces use the reference gamma vectors (stiffness on sum gamma0 x, which
vanishes for any affine deformation, plus a small viscous part).
Tensor components are ordered (RR, ZZ, TT, RZ).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .viscoelastic import maxwell_coefficients, maxwell_dissipation_rate, maxwell_update

# Indices into the material/option vector `par` (float64) of the kernels.
P_K = 0  # bulk modulus (Pa)
P_G0 = 1  # instantaneous shear modulus (Pa)
P_GINF = 2  # relaxed shear modulus (Pa)
P_BETA = 3  # decay rate (1/s)
P_RHO0 = 4  # reference density (kg/m^3)
P_BULK_LIN = 5  # linear bulk viscosity coefficient (-)
P_BULK_QUAD = 6  # quadratic bulk viscosity coefficient, as it enters q (-)
P_JAC_MIN = 7  # smallest corner Jacobian over the reference area before we give up (-)
N_PAR = 8

# Columns of the per-element reference array `ref` (float64, (ne, N_REF)).
R_B0R0 = 0  # dN/dR of nodes 0 and 1 at the centre (1/m); nodes 2, 3 are their negatives
R_B0R1 = 1
R_B0Z0 = 2  # dN/dZ of nodes 0 and 1 (1/m)
R_B0Z1 = 3
R_G0 = 4  # FB hourglass vector, nodes 0 and 1 (nodes 2, 3: 1/2 - g0, -1/2 - g1)
R_G1 = 5
R_RC = 6  # node-averaged reference radius (m)
R_VOL = 7  # reference volume per radian, area times R_RC (m^3)
R_AREA = 8  # reference area (m^2)
R_KHG = 9  # hourglass stiffness (N/m per radian)
R_CHG = 10  # hourglass viscosity (N s/m per radian)
R_INV_RC = 11  # 1 / R_RC (1/m): a product in the loop, not a division
R_INV_2A = 12  # 1 / (2 R_AREA) (1/m^2): twice the current area is 2 A det2, so 1/(2 A det2)
N_REF = 13


# Fields of element_update's per-element output `out` (N_OUT): what the scatter needs.
O_NR0 = 0  # applied element force (-internal - hourglass) on nodes 0 ... 3 along r (N/rad)
O_NZ0 = 4  # ... and along z: the scatter only adds them up
O_HGR = 8  # hourglass force resultants along r and z (N/rad), times gamma_i per node
O_HGZ = 9
O_QR0 = 10  # bulk-viscosity parts of the internal V0 P b0 of nodes 0, 1 (2, 3 the negatives)
O_QR1 = 11
O_QZ0 = 12
O_QZ1 = 13
O_QHOOP = 14  # ... and of the hoop force V0 P_tt / (4 R_c) on every node (ledger)
O_RATE = 15  # 1 / element stable step (1/s): the scatter takes the largest, then 1/it
O_VISC = 16  # Maxwell-arm dissipation over dt_prev (J/rad)
O_OK = 17  # 1.0 if the element is sound, 0.0 if degenerate (or J beyond LOG_RANGE)
O_ZERO = 18  # never written, zero from the caller: where node_slots' unused slots point
N_OUT = 19
# Elements a node belongs to, at most: 4 inside a structured mesh, 3 at the O-grid's core
# corners (ballmesh): node_slots refuses a mesh with more.
MAX_VALENCE = 4

# Fields of the element state `state` (N_STATE): Cbar (RR, ZZ, TT, RZ), then h.
N_STATE = 8
N_GEO = 16  # element_update's scratch: r, z, vr, vz of the four nodes
CHUNK = 32  # elements per chunk of the element loop (8 AVX2 vectors of 4)
# An element counts as compressed (bulk viscosity on, and its linear term c_lin c in the
# stable step) only when -tr D exceeds SQUEEZE_MIN c / L, c / L the element's inverse
# transit time (~6e5 1/s on the default mesh). In flight and after separation the node
# velocities differ by round-off alone, so tr D is ~1e-15 c / L with a random sign; with
# the bare test tr D < 0 that sign switched c_lin c = 0.06 c into the element's step, the
# global step dropped by ~6 % at random, and results moved by ~1e-5 (hit speed) for a 1-ulp
# change of the mesh. 1e-9 c / L (~6e-4 1/s) is 1e6 above that round-off and 1e6 below any
# strain rate of a contact (v / R ~ 800 1/s at 30 m/s); the q it switches on at the
# threshold is 1e-9 c_lin rho c^2, nothing against the stresses.
SQUEEZE_MIN = 1e-9
LOG_RANGE = 2.0**7.5  # log_and_iso is exact to round-off for J in [1/LOG_RANGE, LOG_RANGE]
_LN2 = math.log(2.0)
_THIRD = 1.0 / 3.0


def n_chunks(n_elements: int) -> int:
    """Chunks of CHUNK elements that hold n_elements."""
    return -(-n_elements // CHUNK)


def chunked(rows: np.ndarray) -> np.ndarray:
    """(ne, k) per-element rows as (n_chunks, k CHUNK): within a chunk, column c of the
    rows is contiguous at c CHUNK. The last chunk is padded with copies of row 0 (a sound
    element: its results are computed and never gathered)."""
    ne, k = rows.shape
    nc = n_chunks(ne)
    padded = np.concatenate([rows, np.repeat(rows[:1], nc * CHUNK - ne, axis=0)])
    return np.ascontiguousarray(padded.reshape(nc, CHUNK, k).transpose(0, 2, 1).reshape(nc, -1))


def unchunked(blocks: np.ndarray, n_elements: int, k: int) -> np.ndarray:
    """chunked's inverse: (n_elements, k)."""
    nc = blocks.shape[0]
    return np.ascontiguousarray(
        blocks.reshape(nc, k, CHUNK).transpose(0, 2, 1).reshape(nc * CHUNK, k)[:n_elements])


def node_slots(conn: np.ndarray, n_nodes: int) -> np.ndarray:
    """(2, n_nodes, MAX_VALENCE) uint32 indices into element_update's out, flattened: [0, a]
    node a's forces along r from the elements at it, in element order, [1, a] along z; the
    unused slots point at an O_ZERO entry."""
    ne = conn.shape[0]
    elem = np.repeat(np.arange(ne), 4)
    corner = np.tile(np.arange(4), ne)
    node = np.asarray(conn).ravel()
    index = (elem // CHUNK) * (N_OUT * CHUNK) + (O_NR0 + corner) * CHUNK + elem % CHUNK
    order = np.lexsort((elem, node))
    counts = np.bincount(node, minlength=n_nodes)
    if counts.max() > MAX_VALENCE:
        raise ValueError(f"a node appears {counts.max()} times in the connectivity, at most "
                         f"{MAX_VALENCE}")
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])
    rank = np.arange(4 * ne) - first[node[order]]
    slots = np.full((2, n_nodes, MAX_VALENCE), O_ZERO * CHUNK, dtype=np.uint32)
    slots[0, node[order], rank] = index[order]
    slots[1, node[order], rank] = index[order] + (O_NZ0 - O_NR0) * CHUNK
    return slots


NO_RUN = 0xFFFFFFFF  # corner_runs' mark of a group whose corner nodes are not consecutive
_U1 = np.uint32(1)  # unsigned offsets: an unsigned index needs no negative-index fix-up,
_U2 = np.uint32(2)  # and then LLVM loads the four consecutive nodes as one vector
_U3 = np.uint32(3)


def corner_runs(conn: np.ndarray) -> np.ndarray:
    """(n_chunks CHUNK / 4, 4) uint32: per group of 4 elements of chunked_conn's conn and
    corner, the first node if the group's 4 nodes at that corner are consecutive, else NO_RUN.

    ballmesh numbers its structured blocks row by row, so most groups are such runs (80 % of
    the default mesh's): element_update then gathers them by vector loads.
    """
    groups = np.asarray(conn, dtype=np.int64).reshape(-1, 4, 4)  # group, element, corner
    run = (groups == groups[:, :1, :] + np.arange(4)[None, :, None]).all(axis=1)
    return np.where(run, groups[:, 0, :], NO_RUN).astype(np.uint32)


@numba.njit(cache=True, nogil=True, inline="always")
def _four(a: np.ndarray, start: np.uint32) -> tuple[float, float, float, float]:
    """a[start ... start + 3], by unsigned indices (corner_runs)."""
    return a[start], a[start + _U1], a[start + _U2], a[start + _U3]


@numba.njit(cache=True, nogil=True, inline="always")
def _put_four(a: np.ndarray, at: int, values: tuple[float, float, float, float]) -> None:
    """a[at ... at + 3] = values."""
    a[at] = values[0]
    a[at + 1] = values[1]
    a[at + 2] = values[2]
    a[at + 3] = values[3]


def chunked_conn(conn: np.ndarray) -> np.ndarray:
    """(n_chunks CHUNK, 4) uint32 connectivity, padded with element 0's nodes (unsigned: no
    negative-index fix-up on each of the gather's indirect loads)."""
    nc = n_chunks(conn.shape[0])
    pad = np.repeat(conn[:1], nc * CHUNK - conn.shape[0], axis=0)
    return np.ascontiguousarray(np.concatenate([conn, pad]), dtype=np.uint32)


@numba.njit(cache=True, nogil=True, inline="always", error_model="numpy")
def log_and_iso(jac: float) -> tuple[float, float]:
    """(ln J, J^(-2/3)) by arithmetic alone, so that the element loop vectorises.

    libm calls keep LLVM from vectorising a loop, and numba has no vector math library
    here. J is scaled into [2^-1/2, 2^1/2] by 16, 4 and 2 (branch-free selects); there ln m =
    2 atanh(u), u = (m - 1)/(m + 1), |u| <= 0.172, by its series to u^23 (next term < 1e-18),
    and m^(-2/3) = exp(-2/3 ln m), |argument| <= 0.232, by Taylor to the 13th power (next
    term < 2e-20), both evaluated by Estrin's scheme. Both agree with libm to a few ulp
    (tests/test_solver_ballfe.py).
    """
    m = jac
    k = 0.0
    iso = 1.0
    big = m >= 11.313708498984761  # 2^3.5
    small = m < 0.08838834764831845
    m = m * 0.0625 if big else (m * 16.0 if small else m)
    k = k + 4.0 if big else (k - 4.0 if small else k)
    iso = iso * 0.15749013123685915 if big else (iso * 6.3496042078727974 if small else iso)
    big = m >= 2.8284271247461903  # 2^1.5
    small = m < 0.35355339059327373
    m = m * 0.25 if big else (m * 4.0 if small else m)
    k = k + 2.0 if big else (k - 2.0 if small else k)
    iso = iso * 0.39685026299204984 if big else (iso * 2.5198420997897464 if small else iso)
    big = m >= 1.4142135623730951  # 2^0.5
    small = m < 0.7071067811865476
    m = m * 0.5 if big else (m * 2.0 if small else m)
    k = k + 1.0 if big else (k - 1.0 if small else k)
    iso = iso * 0.6299605249474366 if big else (iso * 1.5874010519681994 if small else iso)
    u = (m - 1.0) / (m + 1.0)
    # Both series by Estrin's scheme (powers u^2, u^4, u^8 and pairs of terms), not Horner's:
    # a dependency chain of 4-5 products instead of 12-14 serial FMAs, which the out-of-order
    # core could not hide over an element update of ~450 vector instructions.
    u2 = u * u
    u4 = u2 * u2
    u8 = u4 * u4
    p = ((1.0 + 1.0 / 3.0 * u2) + (1.0 / 5.0 + 1.0 / 7.0 * u2) * u4) \
        + ((1.0 / 9.0 + 1.0 / 11.0 * u2) + (1.0 / 13.0 + 1.0 / 15.0 * u2) * u4) * u8 \
        + ((1.0 / 17.0 + 1.0 / 19.0 * u2) + (1.0 / 21.0 + 1.0 / 23.0 * u2) * u4) * (u8 * u8)
    ln_m = 2.0 * u * p
    y = -2.0 / 3.0 * ln_m
    y2 = y * y
    y4 = y2 * y2
    y8 = y4 * y4
    # e^y = sum y^k / k!, k = 0 ... 13 (1/13! = 1/6227020800).
    e = ((1.0 + y) + (0.5 + 1.0 / 6.0 * y) * y2) \
        + ((1.0 / 24.0 + 1.0 / 120.0 * y) + (1.0 / 720.0 + 1.0 / 5040.0 * y) * y2) * y4 \
        + (((1.0 / 40320.0 + 1.0 / 362880.0 * y) + (1.0 / 3628800.0 + 1.0 / 39916800.0 * y) * y2)
           + (1.0 / 479001600.0 + 1.0 / 6227020800.0 * y) * y4) * y8
    return k * _LN2 + ln_m, iso * e


# error_model="numpy": IEEE division (no zero check that would branch out of the loop); a
# zero divisor only arises in a degenerate element, which `sound` rejects.
# FAST: contraction into FMAs, reassociation, reciprocals and no signed zeros, which move a
# result by round-off (the guarded impacts by <= 1e-14: tests/test_solver_speed_regression);
# not nnan/ninf, for `sound` relies on NaN failing every comparison.
FAST = {"contract", "arcp", "nsz", "reassoc"}


@numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=FAST)
def element_update(
    xr: np.ndarray,
    xz: np.ndarray,
    vr: np.ndarray,
    vz: np.ndarray,
    dt_prev: float,
    conn: np.ndarray,
    runs: np.ndarray,
    ref: np.ndarray,
    state: np.ndarray,
    par: np.ndarray,
    geo: np.ndarray,
    out: np.ndarray,
    n_elements: int,
) -> tuple[float, float, float, float]:
    """Advance every element's state to x^n and write what its nodes get into out.

    Struct-of-arrays so that the loop vectorises (no call, no branch that leaves it, no
    reduction): xr, xz, vr, vz (nn,) coordinates x^n (m) and velocities v^(n-1/2) (m/s);
    dt_prev the step that led to x^n (s), 0 at the start. Elements come in nc chunks of
    CHUNK (see chunked; the last padded with copies of element 0): conn (nc CHUNK, 4) uint32
    and its corner_runs runs;
    ref (nc, N_REF CHUNK); state (nc, N_STATE CHUNK) the previous Cbar and Maxwell arm strain
    h (-), updated in place; geo (N_GEO CHUNK,) scratch; out (nc, N_OUT CHUNK) overwritten
    but for its O_ZERO row, row k of a chunk at k CHUNK (O_*). element_scatter gathers the
    nodes. n_elements: the real ones (the rest pad the last chunk).

    Returns the ledger's powers (W/rad) of the applied hourglass and bulk-viscosity forces at
    the node velocities v^(n-1/2): (hourglass, bulk) of the new forces F^n, then (hourglass,
    bulk) of the forces F^(n-1) that out held on entry (zeros before the first step). The
    time loop books F^n's work over its step at the mean of v^(n-1/2) and v^(n+1/2), the
    second pair coming from the next call: so the ledger reads the nodes only here.
    """
    k_bulk = par[P_K]
    g0 = par[P_G0]
    ginf = par[P_GINF]
    g1 = g0 - ginf
    beta = par[P_BETA]
    rho0 = par[P_RHO0]
    c_lin = par[P_BULK_LIN]
    c_quad = par[P_BULK_QUAD]
    jac_min = par[P_JAC_MIN]
    modulus = k_bulk + 4.0 / 3.0 * g0
    # c^2 = M / rho = M J / rho0: no division per element.
    c2_per_j = modulus / rho0
    decay, phi = maxwell_coefficients(beta, dt_prev)
    new_hg = 0.0
    new_q = 0.0
    old_hg = 0.0
    old_q = 0.0
    # Per chunk of CHUNK elements: the gather first, then the arithmetic over unit-stride
    # rows whose offsets are compile-time multiples of CHUNK, so that LLVM proves the rows
    # apart and vectorises with no run-time alias checks; indirect loads in that loop would
    # keep it from proving its stores do not alias them.
    for ch in range(state.shape[0]):
        base = ch * CHUNK
        # By groups of 4 elements and corner: a run of consecutive nodes (corner_runs) is
        # four vector loads and stores (the loads first, so that LLVM need not move a load
        # past a store to pair them); else 16 indirect scalar loads.
        for g in range(CHUNK // 4):
            for c in range(4):
                start = runs[base // 4 + g, c]
                col = c * CHUNK + 4 * g
                if start != NO_RUN:
                    rs = _four(xr, start)
                    zs = _four(xz, start)
                    vrs = _four(vr, start)
                    vzs = _four(vz, start)
                    _put_four(geo, col, rs)
                    _put_four(geo, col + 4 * CHUNK, zs)
                    _put_four(geo, col + 8 * CHUNK, vrs)
                    _put_four(geo, col + 12 * CHUNK, vzs)
                else:
                    for t in range(4):
                        n = conn[base + 4 * g + t, c]
                        geo[col + t] = xr[n]
                        geo[col + 4 * CHUNK + t] = xz[n]
                        geo[col + 8 * CHUNK + t] = vr[n]
                        geo[col + 12 * CHUNK + t] = vz[n]
        rf = ref[ch]
        st = state[ch]
        o = out[ch]
        for j in range(CHUNK):
            r0 = geo[0 * CHUNK + j]
            r1 = geo[1 * CHUNK + j]
            r2 = geo[2 * CHUNK + j]
            r3 = geo[3 * CHUNK + j]
            z0 = geo[4 * CHUNK + j]
            z1 = geo[5 * CHUNK + j]
            z2 = geo[6 * CHUNK + j]
            z3 = geo[7 * CHUNK + j]

            # Corner Jacobians: a quad folds when one of them goes through zero.
            c0 = (r1 - r0) * (z3 - z0) - (z1 - z0) * (r3 - r0)
            c1 = (r2 - r1) * (z0 - z1) - (z2 - z1) * (r0 - r1)
            c2 = (r3 - r2) * (z1 - z2) - (z3 - z2) * (r1 - r2)
            c3 = (r0 - r3) * (z2 - z3) - (z0 - z3) * (r2 - r3)
            cmin = min(min(c0, c1), min(c2, c3))

            br0 = rf[R_B0R0 * CHUNK + j]
            br1 = rf[R_B0R1 * CHUNK + j]
            bz0 = rf[R_B0Z0 * CHUNK + j]
            bz1 = rf[R_B0Z1 * CHUNK + j]
            r_ref = rf[R_RC * CHUNK + j]
            inv_r_ref = rf[R_INV_RC * CHUNK + j]
            r02 = r0 - r2
            r13 = r1 - r3
            z02 = z0 - z2
            z13 = z1 - z3
            f_rr = br0 * r02 + br1 * r13
            f_rz = bz0 * r02 + bz1 * r13
            f_zr = br0 * z02 + br1 * z13
            f_zz = bz0 * z02 + bz1 * z13
            rc = 0.25 * (r0 + r1 + r2 + r3)
            # Three divisions per element in all (1/rc, 1/det2 and log_and_iso's): every
            # other quotient is a product with one of them or with reference data.
            inv_rc = 1.0 / rc
            f_tt = rc * inv_r_ref
            det2 = f_rr * f_zz - f_rz * f_zr
            inv_det = 1.0 / det2
            jac = det2 * f_tt
            # NaN fails every comparison, so a non-finite element is degenerate too.
            sound = (cmin > jac_min * rf[R_AREA * CHUNK + j]) and (jac >= 1.0 / LOG_RANGE) and (
                jac <= LOG_RANGE)
            ln_j, iso = log_and_iso(jac)

            # Right Cauchy-Green C = F^T F and its inverse.
            c_rr = f_rr * f_rr + f_zr * f_zr
            c_zz = f_rz * f_rz + f_zz * f_zz
            c_rz = f_rr * f_rz + f_zr * f_zz
            c_tt = f_tt * f_tt
            inv2 = inv_det * inv_det
            ci_rr = c_zz * inv2
            ci_zz = c_rr * inv2
            ci_rz = -c_rz * inv2
            inv_f_tt = r_ref * inv_rc
            ci_tt = inv_f_tt * inv_f_tt

            # Maxwell arm on the isochoric Green strain Cbar/2.
            cb_rr = iso * c_rr
            cb_zz = iso * c_zz
            cb_tt = iso * c_tt
            cb_rz = iso * c_rz
            ho_rr = st[4 * CHUNK + j]
            ho_zz = st[5 * CHUNK + j]
            ho_tt = st[6 * CHUNK + j]
            ho_rz = st[7 * CHUNK + j]
            h_rr = maxwell_update(ho_rr, 0.5 * (cb_rr - st[0 * CHUNK + j]), decay, phi)
            h_zz = maxwell_update(ho_zz, 0.5 * (cb_zz - st[1 * CHUNK + j]), decay, phi)
            h_tt = maxwell_update(ho_tt, 0.5 * (cb_tt - st[2 * CHUNK + j]), decay, phi)
            h_rz = maxwell_update(ho_rz, 0.5 * (cb_rz - st[3 * CHUNK + j]), decay, phi)
            st[0 * CHUNK + j] = cb_rr
            st[1 * CHUNK + j] = cb_zz
            st[2 * CHUNK + j] = cb_tt
            st[3 * CHUNK + j] = cb_rz
            st[4 * CHUNK + j] = h_rr
            st[5 * CHUNK + j] = h_zz
            st[6 * CHUNK + j] = h_tt
            st[7 * CHUNK + j] = h_rz
            v0 = rf[R_VOL * CHUNK + j]
            hh_old = ho_rr * ho_rr + ho_zz * ho_zz + ho_tt * ho_tt + 2.0 * ho_rz * ho_rz
            hh_new = h_rr * h_rr + h_zz * h_zz + h_tt * h_tt + 2.0 * h_rz * h_rz
            # Dashpot power, trapezoidal over the step.
            power_old = maxwell_dissipation_rate(hh_old, g0, ginf, beta)
            power_new = maxwell_dissipation_rate(hh_new, g0, ginf, beta)
            o[O_VISC * CHUNK + j] = 0.5 * (power_old + power_new) * v0 * dt_prev

            # Rate of volume change from v^(n-1/2): tr D = tr(dF/dt F^-1), for bulk viscosity.
            vr0 = geo[8 * CHUNK + j]
            vr1 = geo[9 * CHUNK + j]
            vr2 = geo[10 * CHUNK + j]
            vr3 = geo[11 * CHUNK + j]
            vz0 = geo[12 * CHUNK + j]
            vz1 = geo[13 * CHUNK + j]
            vz2 = geo[14 * CHUNK + j]
            vz3 = geo[15 * CHUNK + j]
            dr02 = vr0 - vr2
            dr13 = vr1 - vr3
            dz02 = vz0 - vz2
            dz13 = vz1 - vz3
            fd_rr = br0 * dr02 + br1 * dr13
            fd_rz = bz0 * dr02 + bz1 * dr13
            fd_zr = br0 * dz02 + br1 * dz13
            fd_zz = bz0 * dz02 + bz1 * dz13
            trace = (fd_rr * f_zz - fd_rz * f_zr - fd_zr * f_rz + fd_zz * f_rr) * inv_det + 0.25 * (
                vr0 + vr1 + vr2 + vr3
            ) * inv_rc

            # Current geometry: stable step and bulk viscosity length.
            a2 = (r2 - r0) * (z3 - z1) - (r3 - r1) * (z2 - z0)
            # a2 = 2 A det2 (the centre Jacobian of a bilinear quad is a quarter of its area).
            inv = inv_det * rf[R_INV_2A * CHUNK + j]
            cr0 = (z1 - z3) * inv
            cr1 = (z2 - z0) * inv
            cz0 = (r3 - r1) * inv
            cz1 = (r0 - r2) * inv
            bb = 2.0 * (cr0 * cr0 + cr1 * cr1 + cz0 * cz0 + cz1 * cz1) + 0.25 * (inv_rc * inv_rc)
            cwave = math.sqrt(c2_per_j * jac)
            inv_length = math.sqrt(bb)
            # Compression only; a sound element has a2 > 0, so lq is real there. "Compressed"
            # means -tr D above SQUEEZE_MIN c / L, not tr D < 0: see SQUEEZE_MIN.
            lq = math.sqrt(0.5 * abs(a2))
            squeezed = -trace > SQUEEZE_MIN * cwave * inv_length
            # J rho = rho0.
            tau_q = rho0 * lq * (c_quad * lq * trace * trace - c_lin * cwave * trace) \
                if squeezed else 0.0
            qb = c_lin * cwave - c_quad * lq * trace if squeezed else 0.0
            o[O_RATE * CHUNK + j] = inv_length * (qb + math.sqrt(qb * qb + cwave * cwave))

            # Second Piola-Kirchhoff stress S = S_vol + S_relaxed + S_arm (+ S_q for the force).
            tr_c3 = (c_rr + c_zz + c_tt) * _THIRD
            hc3 = (h_rr * c_rr + h_zz * c_zz + h_tt * c_tt + 2.0 * h_rz * c_rz) * _THIRD
            a_eq = ginf * iso
            a_arm = 2.0 * g1 * iso
            vol = k_bulk * ln_j - tau_q
            s_rr = (vol - a_eq * tr_c3 - a_arm * hc3) * ci_rr + a_eq + a_arm * h_rr
            s_zz = (vol - a_eq * tr_c3 - a_arm * hc3) * ci_zz + a_eq + a_arm * h_zz
            s_tt = (vol - a_eq * tr_c3 - a_arm * hc3) * ci_tt + a_eq + a_arm * h_tt
            s_rz = (vol - a_eq * tr_c3 - a_arm * hc3) * ci_rz + a_arm * h_rz
            # First Piola-Kirchhoff P = F S; nodal force = V0 P b0 (+ hoop V0 P_tt / (4 R_c)).
            p_rr = f_rr * s_rr + f_rz * s_rz
            p_rz = f_rr * s_rz + f_rz * s_zz
            p_zr = f_zr * s_rr + f_zz * s_rz
            p_zz = f_zr * s_rz + f_zz * s_zz
            hoop = 0.25 * v0 * f_tt * s_tt * inv_r_ref
            fr0 = v0 * (p_rr * br0 + p_rz * bz0)
            fr1 = v0 * (p_rr * br1 + p_rz * bz1)
            fz0 = v0 * (p_zr * br0 + p_zz * bz0)
            fz1 = v0 * (p_zr * br1 + p_zz * bz1)
            # The ledger's powers at v^(n-1/2). F^(n-1)'s from what out still holds; F^n's
            # bulk part is V0 tau_q tr D (the q forces below are V0 tau_q F^-T b0 and
            # V0 tau_q / (4 rc): their power is V0 tau_q tr(dF/dt F^-1)).
            real = 1.0 if base + j < n_elements else 0.0
            g_0 = rf[R_G0 * CHUNK + j]
            g_1 = rf[R_G1 * CHUNK + j]
            g_2 = 0.5 - g_0
            g_3 = -0.5 - g_1
            gv_r = g_0 * vr0 + g_1 * vr1 + g_2 * vr2 + g_3 * vr3
            gv_z = g_0 * vz0 + g_1 * vz1 + g_2 * vz2 + g_3 * vz3
            q_hoop = o[O_QHOOP * CHUNK + j]
            q_r0 = o[O_QR0 * CHUNK + j]
            q_r1 = o[O_QR1 * CHUNK + j]
            old_q -= real * ((q_r0 + q_hoop) * vr0 + (q_r1 + q_hoop) * vr1
                             + (q_hoop - q_r0) * vr2 + (q_hoop - q_r1) * vr3
                             + o[O_QZ0 * CHUNK + j] * (vz0 - vz2)
                             + o[O_QZ1 * CHUNK + j] * (vz1 - vz3))
            old_hg -= real * (o[O_HGR * CHUNK + j] * gv_r + o[O_HGZ * CHUNK + j] * gv_z)
            new_q += real * v0 * tau_q * trace

            # The bulk-viscosity part alone, for the ledger: S_q = -tau_q C^-1, so P_q = F S_q
            # = -tau_q F^-T and its hoop part -tau_q / F_tt.
            wq = -v0 * tau_q * inv_det
            o[O_QHOOP * CHUNK + j] = -0.25 * v0 * tau_q * inv_rc
            o[O_QR0 * CHUNK + j] = wq * (f_zz * br0 - f_zr * bz0)
            o[O_QR1 * CHUNK + j] = wq * (f_zz * br1 - f_zr * bz1)
            o[O_QZ0 * CHUNK + j] = wq * (f_rr * bz0 - f_rz * br0)
            o[O_QZ1 * CHUNK + j] = wq * (f_rr * bz1 - f_rz * br1)

            # Flanagan-Belytschko hourglass on the reference gamma vectors.
            k_h = rf[R_KHG * CHUNK + j]
            c_h = rf[R_CHG * CHUNK + j]
            hg_r = k_h * (g_0 * r0 + g_1 * r1 + g_2 * r2 + g_3 * r3) + c_h * gv_r
            hg_z = k_h * (g_0 * z0 + g_1 * z1 + g_2 * z2 + g_3 * z3) + c_h * gv_z
            o[O_HGR * CHUNK + j] = hg_r
            o[O_HGZ * CHUNK + j] = hg_z
            # What each node gets, here in the vector loop rather than in the scatter.
            o[(O_NR0 + 0) * CHUNK + j] = -fr0 - hoop - hg_r * g_0
            o[(O_NR0 + 1) * CHUNK + j] = -fr1 - hoop - hg_r * g_1
            o[(O_NR0 + 2) * CHUNK + j] = fr0 - hoop - hg_r * g_2
            o[(O_NR0 + 3) * CHUNK + j] = fr1 - hoop - hg_r * g_3
            o[(O_NZ0 + 0) * CHUNK + j] = -fz0 - hg_z * g_0
            o[(O_NZ0 + 1) * CHUNK + j] = -fz1 - hg_z * g_1
            o[(O_NZ0 + 2) * CHUNK + j] = fz0 - hg_z * g_2
            o[(O_NZ0 + 3) * CHUNK + j] = fz1 - hg_z * g_3
            new_hg -= real * (hg_r * gv_r + hg_z * gv_z)
            o[O_OK * CHUNK + j] = 1.0 if sound else 0.0
    return new_hg, new_q, old_hg, old_q


@numba.njit(cache=True, nogil=True, fastmath=False)
def node_sums(slots: np.ndarray, flat: np.ndarray, f: np.ndarray) -> None:
    """f[k, a] = the sum of flat over node a's slots[k, a] (node_slots), k = r, z (N/rad)."""
    # No fastmath, and said so: numba passes an unset flag down from the caller (the
    # fastmath element_scatter), which would let LLVM reassociate these sums. In element
    # order they are what a scatter of += in element order adds (an O_ZERO slot adds 0).
    for k in range(2):
        for a in range(slots.shape[1]):
            f[k, a] = ((flat[slots[k, a, 0]] + flat[slots[k, a, 1]]) + flat[slots[k, a, 2]]) \
                + flat[slots[k, a, 3]]


@numba.njit(cache=True, nogil=True, fastmath=FAST)
def element_scatter(
    n_elements: int, slots: np.ndarray, out: np.ndarray, f: np.ndarray
) -> tuple[int, float, float]:
    """Gather element_update's out into the applied element forces f ((2, nn), overwritten).

    The first n_elements of out (chunked) are real, its O_ZERO row zero; slots: node_slots
    of the connectivity. f is -(internal) - hourglass (N/rad), summed node by node in element
    order. Returns (first degenerate element or -1, smallest element step (s), energy
    dissipated by the Maxwell arms over the step (J/rad)).
    """
    # Soundness, smallest step and dissipation first, over whole rows (vector loops). The
    # padding copies element 0, so its O_OK and O_RATE are element 0's: only O_VISC is
    # masked. 1/x is monotone and correctly rounded, so 1/(largest rate) is the smallest
    # 1/rate exactly: one division a step, not one per element.
    ok = 1.0
    rate = 0.0
    visc = 0.0
    for ch in range(out.shape[0]):
        o = out[ch]
        for j in range(CHUNK):
            ok = min(ok, o[O_OK * CHUNK + j])
            rate = max(rate, o[O_RATE * CHUNK + j])
            visc += o[O_VISC * CHUNK + j] if ch * CHUNK + j < n_elements else 0.0
    dt_min = 1.0 / rate
    if ok == 0.0:
        for e in range(n_elements):
            if out[e // CHUNK, O_OK * CHUNK + e % CHUNK] == 0.0:
                return e, dt_min, visc
    # Node by node (a gather): each node's sum is independent, where a scatter of += chains
    # a load on the store before it at every shared node.
    node_sums(slots, out.reshape(-1), f)
    return -1, dt_min, visc


def element_forces(
    x: np.ndarray,
    v: np.ndarray,
    dt_prev: float,
    conn: np.ndarray,
    ref: np.ndarray,
    cbar: np.ndarray,
    hist: np.ndarray,
    par: np.ndarray,
    f: np.ndarray,
) -> tuple[int, float, float]:
    """Advance element state to x^n and gather nodal forces there (node-major arrays).

    x, v: (nn, 2) coordinates x^n (m) and velocities v^(n-1/2) (m/s); dt_prev: the step that
    led to x^n (s), 0 at the start. conn: (ne, 4) int32; ref: (ne, N_REF) reference data.
    cbar, hist: (ne, 4) previous isochoric C and Maxwell arm strain h (-), updated in place.
    f: (nn, 2) overwritten: the applied element force (N/rad).
    Returns (first degenerate element or -1, smallest element step L/(Q+sqrt(Q^2+c^2)) (s),
    energy dissipated by the Maxwell arms over dt_prev (J/rad)). The time loop calls
    element_update and element_scatter on chunked struct-of-arrays; this is the same for
    one call on the node-major arrays the set-up and the tests hold.
    """
    ne = conn.shape[0]
    nc = n_chunks(ne)
    state = chunked(np.hstack([cbar, hist]))
    out = np.zeros((nc, N_OUT * CHUNK))  # O_ZERO too
    ref_c = chunked(np.ascontiguousarray(ref, dtype=np.float64))
    conn_c = chunked_conn(conn)
    element_update(np.ascontiguousarray(x[:, 0]), np.ascontiguousarray(x[:, 1]),
                   np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1]), dt_prev,
                   conn_c, corner_runs(conn_c), ref_c, state, par, np.empty(N_GEO * CHUNK), out, ne)
    nn = x.shape[0]
    ft = np.empty((2, nn))
    bad, dt_min, visc = element_scatter(ne, node_slots(conn, nn), out, ft)
    flat = unchunked(state, ne, N_STATE)
    cbar[:, :] = flat[:, :4]
    hist[:, :] = flat[:, 4:]
    f[:, :] = ft.T
    return bad, dt_min, visc


@numba.njit(cache=True, nogil=True, fastmath=FAST)
def stored_energy(
    x: np.ndarray, conn: np.ndarray, ref: np.ndarray, hist: np.ndarray, par: np.ndarray
) -> float:
    """Strain energy of the ball (J per radian) at coordinates x (m): sum of V0 W(F)."""
    k_bulk = par[P_K]
    ginf = par[P_GINF]
    g1 = par[P_G0] - ginf
    total = 0.0
    for e in range(conn.shape[0]):
        n0 = conn[e, 0]
        n1 = conn[e, 1]
        n2 = conn[e, 2]
        n3 = conn[e, 3]
        r02 = x[n0, 0] - x[n2, 0]
        r13 = x[n1, 0] - x[n3, 0]
        z02 = x[n0, 1] - x[n2, 1]
        z13 = x[n1, 1] - x[n3, 1]
        f_rr = ref[e, R_B0R0] * r02 + ref[e, R_B0R1] * r13
        f_rz = ref[e, R_B0Z0] * r02 + ref[e, R_B0Z1] * r13
        f_zr = ref[e, R_B0R0] * z02 + ref[e, R_B0R1] * z13
        f_zz = ref[e, R_B0Z0] * z02 + ref[e, R_B0Z1] * z13
        f_tt = 0.25 * (x[n0, 0] + x[n1, 0] + x[n2, 0] + x[n3, 0]) / ref[e, R_RC]
        ln_j = math.log((f_rr * f_zz - f_rz * f_zr) * f_tt)
        tr_c = f_rr * f_rr + f_zr * f_zr + f_rz * f_rz + f_zz * f_zz + f_tt * f_tt
        hh = hist[e, 0] ** 2 + hist[e, 1] ** 2 + hist[e, 2] ** 2 + 2.0 * hist[e, 3] ** 2
        w = 0.5 * k_bulk * ln_j * ln_j + 0.5 * ginf * (math.exp(-2.0 / 3.0 * ln_j) * tr_c - 3.0)
        total += ref[e, R_VOL] * (w + g1 * hh)
    return total
