"""Numba kernel: the lowest eigenpairs of a symmetric-definite banded pencil (K, M).

Eigenvalues: LAPACK's banded reduction to a standard, then tridiagonal, problem (dpbstf,
dsbgst, dsbtrd, no vectors, O(n^2 kd)) and dsterf. Vectors: inverse iteration on the
banded K - lambda M itself, O(n kd^2) each. LAPACK's own banded drivers (dsbgvx)
accumulate the n x n transforms for the vectors instead, O(n^3), no faster than the dense
solver at the bat's n ~ 200; and its band LU and solve (dgbtrf, dgbtrs) call a BLAS
routine per column, ~80 us an eigenvalue (one LU, two solves) at that n against ~13 us
for band_lu and band_solve here, which are their steps for one right-hand side, inline,
compiled for the band's width as a constant (the beam's 3, the ring hoop's 4): loops of
fixed trip count, split where the band's ends shorten them, the same arithmetic in the
same order as the general loops (the vectors are theirs to the bit).

The LAPACK routines are scipy's (scipy.linalg.cython_lapack), bound to symbol names that
the compiled code refers to by name, so the kernel can be cached (a ctypes pointer in the
kernel would be a dynamic global, which numba does not cache).
"""

from __future__ import annotations

import llvmlite.binding as ll
import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import get_cython_function_address, intrinsic

# Iterations of inverse iteration per eigenvalue. The shift is the eigenvalue to about
# eps lambda_max (absolute), so each iteration cuts the other modes' share by about
# eps lambda_max / gap: from a random start, one leaves the bats' vectors M-orthogonal to
# 2-5e-10, two to 3-9e-12 (measured on ash, aluminum, reinforced), at rounding.
ITERATIONS = 2
_ARGS = {"dpbstf": 6, "dsbgst": 13, "dsbtrd": 12, "dsterf": 4}
_VP = types.voidptr


def _bind(name: str) -> types.ExternalFunction:
    """scipy's LAPACK routine `name`, callable from jitted code (all arguments by pointer)."""
    symbol = f"batrig_{name}"
    ll.add_symbol(symbol, get_cython_function_address("scipy.linalg.cython_lapack", name))
    return types.ExternalFunction(symbol, types.void(*([_VP] * _ARGS[name])))


dpbstf = _bind("dpbstf")
dsbgst = _bind("dsbgst")
dsbtrd = _bind("dsbtrd")
dsterf = _bind("dsterf")


@intrinsic
def _ptr(typingctx, arr):  # noqa: ANN001, ANN202 - numba's intrinsic protocol
    """The address of an array's first element, as a void pointer (LAPACK's arguments)."""

    def codegen(context, builder, sig, args):  # noqa: ANN001, ANN202
        ary = context.make_array(sig.args[0])(context, builder, args[0])
        return builder.bitcast(ary.data, cgutils.voidptr_t)

    return _VP(arr), codegen


@numba.njit(cache=True, nogil=True)
def band_matvec(band: np.ndarray, x: np.ndarray, out: np.ndarray) -> None:
    """out = A x, A symmetric given by its lower band (band[j, d] = A[j + d, j]).

    Row by row, each row's sum in a register: its diagonal term, then the columns left of
    it, then right of it, each in ascending column (the order a column-by-column loop adds
    them in, so the sum is that loop's to the bit, without its chain through memory).
    """
    _band_matvec(band, x, out, band.shape[1] - 1)


@numba.njit(nogil=True, inline="always")
def _band_matvec(band: np.ndarray, x: np.ndarray, out: np.ndarray, kd: int) -> float:
    """band_matvec with kd = band.shape[1] - 1 given (a constant fixes its loops); returns
    x . out, its terms added in ascending row as the rows are made."""
    n = band.shape[0]
    dot = 0.0
    head = min(kd, n)  # rows with fewer than kd columns left of the diagonal
    tail = max(n - kd, head)  # rows from here have fewer than kd right of it
    for i in range(head):
        out[i] = _row(band, x, i, min(kd, i), min(kd, n - 1 - i))
        dot += x[i] * out[i]
    for i in range(head, tail):
        out[i] = _row(band, x, i, kd, kd)
        dot += x[i] * out[i]
    for i in range(tail, n):
        out[i] = _row(band, x, i, min(kd, i), n - 1 - i)
        dot += x[i] * out[i]
    return dot


@numba.njit(nogil=True, inline="always")
def _row(band: np.ndarray, x: np.ndarray, i: int, left: int, right: int) -> float:
    """Row i of A x with its left and right terms (their counts given)."""
    acc = band[i, 0] * x[i]
    for d in range(left, 0, -1):
        acc += band[i - d, d] * x[i - d]
    for d in range(1, right + 1):
        acc += band[i, d] * x[i + d]
    return acc


@numba.njit(cache=True, nogil=True)
def pencil_eigenvalues(kband: np.ndarray, mband: np.ndarray, out: np.ndarray) -> int:
    """All eigenvalues of (K, M), ascending, into out (n,); LAPACK's info (0: success).

    kband, mband: lower bands (n, kd + 1), band[j, d] = A[j + d, j]; left unchanged.
    """
    n, w = kband.shape
    # C order (n, kd + 1) is Fortran's (kd + 1, n) band storage. Plain loops and np.empty
    # only: each numpy routine used here adds functions that every process loading the
    # cached kernel must link (list-built arrays, copies and BLAS calls cost ~10 ms there).
    a = np.empty((n, w))
    b = np.empty((n, w))
    for j in range(n):
        for d in range(w):
            a[j, d] = kband[j, d]
            b[j, d] = mband[j, d]
    ints = np.empty(5, np.int32)  # n, kd, ld, 1, info
    ints[0], ints[1], ints[2], ints[3], ints[4] = n, w - 1, w, 1, 0
    chars = np.empty(2, np.uint8)
    chars[0], chars[1] = 76, 78  # "L", "N"
    uplo, vect = chars[0:], chars[1:]
    n_, kd, ld, one, info = ints[0:], ints[1:], ints[2:], ints[3:], ints[4:]
    dpbstf(_ptr(uplo), _ptr(n_), _ptr(kd), _ptr(b), _ptr(ld), _ptr(info))
    if ints[4] != 0:
        return ints[4]
    x = np.empty(1)
    work = np.empty(2 * n)
    dsbgst(_ptr(vect), _ptr(uplo), _ptr(n_), _ptr(kd), _ptr(kd), _ptr(a), _ptr(ld), _ptr(b),
           _ptr(ld), _ptr(x), _ptr(one), _ptr(work), _ptr(info))
    if ints[4] != 0:
        return ints[4]
    e = np.empty(n)
    dsbtrd(_ptr(vect), _ptr(uplo), _ptr(n_), _ptr(kd), _ptr(a), _ptr(ld), _ptr(out), _ptr(e),
           _ptr(x), _ptr(one), _ptr(work), _ptr(info))
    if ints[4] != 0:
        return ints[4]
    dsterf(_ptr(n_), _ptr(out), _ptr(e), _ptr(info))
    return ints[4]


@numba.njit(cache=True, nogil=True)
def inverse_iteration(kband: np.ndarray, mband: np.ndarray, values: np.ndarray,
                      start: np.ndarray, vectors: np.ndarray, mvectors: np.ndarray) -> None:
    """vectors[i] (n,): the M-normalised eigenvector of (K, M) at eigenvalue values[i];
    mvectors[i] = M vectors[i].

    Inverse iteration from `start` (n,) with the shift values[i]; the sign makes the
    largest component positive.
    """
    # The band's width a constant where it is the beam's (3) or the ring hoop's (4): the
    # inlined loops then have fixed trip counts, which LLVM unrolls (the same arithmetic).
    kd = kband.shape[1] - 1
    if kd == 3:
        _inverse_iteration(kband, mband, values, start, vectors, mvectors, 3)
    elif kd == 4:
        _inverse_iteration(kband, mband, values, start, vectors, mvectors, 4)
    else:
        _inverse_iteration(kband, mband, values, start, vectors, mvectors, kd)


@numba.njit(nogil=True, inline="always")
def _inverse_iteration(kband: np.ndarray, mband: np.ndarray, values: np.ndarray,
                       start: np.ndarray, vectors: np.ndarray, mvectors: np.ndarray,
                       kd: int) -> None:
    """inverse_iteration for half-bandwidth kd (kband.shape[1] - 1)."""
    n = kband.shape[0]
    w = kd + 1
    ld = 3 * kd + 1  # LU's band: kl rows of fill above ku + 1 + kl
    diag = 2 * kd
    g = np.empty((n, ld))  # C order (n, ld) is Fortran's (ld, n)
    ipiv = np.empty(n, np.int32)
    y = np.empty(n)
    my = np.empty(n)
    mstart = np.empty(n)
    _band_matvec(mband, start, mstart, kd)
    for i in range(values.shape[0]):
        shift = values[i]
        scale = 0.0
        # Only the fill (the top kd rows) needs zeros: the matrix's band is written below,
        # and entries outside the matrix are neither read nor written by the LU or solve.
        for j in range(n):
            for c in range(kd):
                g[j, c] = 0.0
        for j in range(n):
            for d in range(min(w, n - j)):
                v = kband[j, d] - shift * mband[j, d]
                g[j, diag + d] = v  # A[j + d, j], below the diagonal
                g[j + d, diag - d] = v  # A[j, j + d], its mirror above
                scale = max(scale, abs(v))
        _band_lu(g, kd, ipiv, 2.2e-16 * max(scale, 1e-300))
        for j in range(n):
            y[j] = mstart[j]
        norm = 1.0
        x = vectors[i]
        for it in range(ITERATIONS):
            _band_solve(g, ipiv, kd, y)  # y = (K - shift M)^-1 M x
            # my = M y and its norm y . my, each row's term added as the row is made (the
            # ascending order a separate sum over the finished my takes).
            norm = np.sqrt(_band_matvec(mband, y, my, kd))
            if it < ITERATIONS - 1:
                for j in range(n):
                    y[j] = my[j] / norm  # M x, the next right-hand side
        for j in range(n):
            x[j] = y[j] / norm
        big = 0
        for j in range(n):
            if abs(x[j]) > abs(x[big]):
                big = j
        sign = 1.0 if x[big] > 0.0 else -1.0
        for j in range(n):
            x[j] *= sign
            mvectors[i, j] = (sign / norm) * my[j]


@numba.njit(cache=True, nogil=True)
def band_solve(g: np.ndarray, ipiv: np.ndarray, kd: int, b: np.ndarray) -> None:
    """Overwrite b (n,) with A^-1 b, A = P L U as band_lu left it in g (kl = ku = kd)."""
    _band_solve(g, ipiv, kd, b)


@numba.njit(nogil=True, inline="always")
def _band_solve(g: np.ndarray, ipiv: np.ndarray, kd: int, b: np.ndarray) -> None:
    """band_solve's steps, inlined where it is called (a constant kd then fixes its loops:
    each loop is split where its trip count stops being kd's, the same steps in order)."""
    n = b.shape[0]
    diag = 2 * kd  # U's diagonal in g's rows; L's multipliers below it, U's rows above
    body = max(n - kd, 0)  # the columns with kd multipliers below the diagonal
    for j in range(min(body, n - 1)):
        p = ipiv[j]
        if p != j:
            b[p], b[j] = b[j], b[p]
        for i in range(1, kd + 1):
            b[j + i] -= g[j, diag + i] * b[j]
    for j in range(body, n - 1):
        p = ipiv[j]
        if p != j:
            b[p], b[j] = b[j], b[p]
        for i in range(1, n - j):
            b[j + i] -= g[j, diag + i] * b[j]
    # Back substitution row by row, U[k, j] = g[j, diag + k - j]: each row's sum in a
    # register, its terms from the farthest column in, the order in which a column-by-
    # column sweep (dgbtrs's) subtracts them, so the result is that sweep's to the bit.
    top = max(n - diag, 0)  # rows k < top have all 2 kd terms of U to the right
    for k in range(n - 1, top - 1, -1):
        acc = b[k]
        for j in range(n - 1, k, -1):
            acc -= g[j, diag + k - j] * b[j]
        b[k] = acc / g[k, diag]
    for k in range(top - 1, -1, -1):
        acc = b[k]
        for t in range(diag, 0, -1):
            acc -= g[k + t, diag - t] * b[k + t]
        b[k] = acc / g[k, diag]


@numba.njit(cache=True, nogil=True)
def half_bandwidth(a: np.ndarray, dofs: np.ndarray) -> int:
    """The largest |i - j| over the nonzero entries of a[dofs][:, dofs] (a square, dofs
    (n,) int64 indices into it), read in place."""
    n = dofs.shape[0]
    kd = 0
    for i in range(n):  # row i's farthest nonzeros, sought from both ends inwards
        row = dofs[i]
        for j in range(i - kd):
            if a[row, dofs[j]] != 0.0:
                kd = i - j
                break
        for j in range(n - 1, i + kd, -1):
            if a[row, dofs[j]] != 0.0:
                kd = j - i
                break
    return kd


@numba.njit(cache=True, nogil=True)
def band_lu(g: np.ndarray, kd: int, ipiv: np.ndarray, tiny: float) -> None:
    """Factor A = P L U in place, partial pivoting, kl = ku = kd; dgbtf2's steps.

    g (n, 3 kd + 1) holds A as LAPACK's general band (g[c, 2 kd + r - c] = A[r, c]) with
    its top kd rows (the fill) zero; ipiv (n,) gets the pivot rows (0-based). The shift is
    an eigenvalue, so U may be singular to working precision: a pivot that is exactly
    zero becomes `tiny` (the shift's rounding), which the solve then amplifies along the
    eigenvector, as inverse iteration means it to.
    """
    _band_lu(g, kd, ipiv, tiny)


@numba.njit(nogil=True, inline="always")
def _band_lu(g: np.ndarray, kd: int, ipiv: np.ndarray, tiny: float) -> None:
    """band_lu's steps, inlined where it is called (a constant kd then fixes its loops)."""
    n = g.shape[0]
    ju = 0  # the last column that row swaps and updates have reached
    body = max(n - kd, 0)  # the columns with kd entries below the diagonal
    for j in range(body):
        ju = _lu_column(g, kd, ipiv, tiny, j, kd, ju)
    for j in range(body, n):
        ju = _lu_column(g, kd, ipiv, tiny, j, n - 1 - j, ju)


@numba.njit(nogil=True, inline="always")
def _lu_column(g: np.ndarray, kd: int, ipiv: np.ndarray, tiny: float, j: int, km: int,
               ju: int) -> int:
    """band_lu's step at column j, which has km = min(kd, n - 1 - j) entries below the
    diagonal; the new ju (the last column that swaps and updates have reached)."""
    n = g.shape[0]
    diag = 2 * kd
    jp = 0
    for r in range(1, km + 1):
        if abs(g[j, diag + r]) > abs(g[j, diag + jp]):
            jp = r
    ipiv[j] = j + jp
    if g[j, diag + jp] == 0.0:
        g[j, diag + jp] = tiny
    ju = max(ju, min(j + kd + jp, n - 1))
    if jp != 0:
        for c in range(j, ju + 1):  # swap rows j and j + jp over columns j..ju
            a, b = diag + j - c, diag + j + jp - c
            g[c, a], g[c, b] = g[c, b], g[c, a]
    inv = 1.0 / g[j, diag]
    for r in range(1, km + 1):
        g[j, diag + r] *= inv
    for c in range(j + 1, ju + 1):
        u = g[c, diag + j - c]
        if u != 0.0:
            for r in range(1, km + 1):
                g[c, diag + j + r - c] -= g[j, diag + r] * u
    return ju


@numba.njit(cache=True, nogil=True)
def pencil_checks(kband: np.ndarray, values: np.ndarray, vectors: np.ndarray,
                  mvectors: np.ndarray, lam_max: float) -> tuple[float, float]:
    """(largest |v_i . M v_k - delta_ik| over the vectors (count, n), M-orthonormality's
    error; largest max|K v_i - values[i] M v_i| / (eps lam_max max|M v_i|), each residual
    in units of the eigenvalue's rounding); kband K's lower band, mvectors = M vectors,
    lam_max the pencil's largest eigenvalue ((rad/s)^2)."""
    kd = kband.shape[1] - 1
    if kd == 3:  # the band's width a constant where it is the beam's (inverse_iteration)
        return _pencil_checks(kband, values, vectors, mvectors, lam_max, 3)
    if kd == 4:
        return _pencil_checks(kband, values, vectors, mvectors, lam_max, 4)
    return _pencil_checks(kband, values, vectors, mvectors, lam_max, kd)


@numba.njit(nogil=True, inline="always")
def _pencil_checks(kband: np.ndarray, values: np.ndarray, vectors: np.ndarray,
                   mvectors: np.ndarray, lam_max: float, kd: int) -> tuple[float, float]:
    """pencil_checks for half-bandwidth kd."""
    count, n = vectors.shape
    # The Gram matrix's upper triangle, each entry a dot product over four interleaved
    # partial sums (independent chains: the sum's order is free, it is only measured).
    orth = 0.0
    body = n - n % 4
    for i in range(count):
        for k in range(i, count):
            a0 = a1 = a2 = a3 = 0.0
            for j in range(0, body, 4):
                a0 += vectors[i, j] * mvectors[k, j]
                a1 += vectors[i, j + 1] * mvectors[k, j + 1]
                a2 += vectors[i, j + 2] * mvectors[k, j + 2]
                a3 += vectors[i, j + 3] * mvectors[k, j + 3]
            for j in range(body, n):
                a0 += vectors[i, j] * mvectors[k, j]
            dot = (a0 + a1) + (a2 + a3)
            orth = max(orth, abs(dot - (1.0 if k == i else 0.0)))
    worst = 0.0
    kv = np.empty(n)
    for i in range(count):
        _band_matvec(kband, vectors[i], kv, kd)
        residual = 0.0
        scale = 0.0
        for r in range(n):
            residual = max(residual, abs(kv[r] - values[i] * mvectors[i, r]))
            scale = max(scale, abs(mvectors[i, r]))
        unit = 2.220446049250313e-16 * lam_max * scale
        if unit > 0.0:
            worst = max(worst, residual / unit)
        elif residual > 0.0:  # no scale to measure it by (K = 0): too large, whatever it is
            worst = np.inf
    return orth, worst


@numba.njit(cache=True, nogil=True)
def banded_eigenpairs(kband: np.ndarray, mband: np.ndarray, start: np.ndarray,
                      values: np.ndarray, vectors: np.ndarray, mvectors: np.ndarray,
                      others: np.ndarray) -> tuple[int, int, float, float]:
    """values (n,): all eigenvalues of (K, M), ascending; vectors, mvectors (count, n): the
    M-normalised eigenvectors, and M times them, of those of the lowest count eigenvalues
    of values and others together that are the pencil's (others: (n_o,) ascending, the
    eigenvalues of DOFs solved apart). Returns (LAPACK's info, how many vectors were made:
    the first rows of vectors, and pencil_checks' two figures for them: 0 if none).

    One entry point for both steps: a process loads each cached kernel it calls, ~3 ms
    apiece, and this is the only one the Python side needs.
    """
    info = pencil_eigenvalues(kband, mband, values)
    if info != 0:
        return info, 0, 0.0, 0.0
    mine, theirs = 0, 0  # the merge of values and others, up to count
    while mine + theirs < vectors.shape[0]:
        if theirs < others.shape[0] and (mine == values.shape[0] or others[theirs] < values[mine]):
            theirs += 1
        else:
            mine += 1
    inverse_iteration(kband, mband, values[:mine], start, vectors[:mine], mvectors[:mine])
    if mine == 0:
        return info, 0, 0.0, 0.0
    orth, residual = pencil_checks(kband, values[:mine], vectors[:mine], mvectors[:mine],
                                   values[values.shape[0] - 1])
    return info, mine, orth, residual
