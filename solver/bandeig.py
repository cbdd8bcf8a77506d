"""The lowest eigenpairs of a symmetric-definite pencil (K, M) that is banded.

The bat's Timoshenko beam couples a node only to its neighbours (half-bandwidth 3 in
[w0, th0, w1, th1, ...]), so its pencil's lowest modes cost O(n kd^2) each by inverse
iteration on the band (solver/bandeig_kernels.py) against O(n^3) for the dense solver.
A pencil whose band is wide, or whose eigenvalues are so close that inverse iteration
cannot keep their vectors M-orthogonal, goes to scipy's dense solver instead.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.linalg

from .bandeig_kernels import banded_eigenpairs, half_bandwidth
from .errors import ModelError

# Beyond this half-bandwidth (as a fraction of n) the band saves little over dense.
DENSE_ABOVE = 0.25
# Inverse iteration leaves each vector's share of another mode at about
# eps lambda_max / gap; where the vectors' M-inner products exceed this, two eigenvalues
# are too close for it and the dense solver serves. 1e-10 keeps a modal sum's error 1e4
# inside the 1e-6 (relative, hit speed and omega) that a faster computation may move
# results by, and 10x above the bats' own (3-9e-12).
ORTHOGONALITY = 1e-10
# A vector that still carries a mode outside the returned ones passes that check; its
# residual K v - lambda M v does not. Bound: RESIDUAL eps lambda_max max|M v| per vector
# (the bats' vectors reach 0.4 of eps lambda_max max|M v|; a share d of another mode adds
# ~d lambda_max max|M v|, so the bound holds every vector's error to ~64 eps).
RESIDUAL = 64.0
# (Both measured by the kernel as it finishes: bandeig_kernels.pencil_checks.)
_START_SEED = 14  # the fixed start of inverse iteration: the same pencil, the same vectors


def lower_band(a: np.ndarray, kd: int, dofs: np.ndarray | None = None) -> np.ndarray:
    """(n, kd + 1) lower band of symmetric a: band[j, d] = a[j + d, j] (0 past the end); of
    a[dofs][:, dofs] if dofs (n,) is given (gathered, the block not formed)."""
    if dofs is None:
        dofs = np.arange(a.shape[0])
    n = len(dofs)
    band = np.zeros((n, kd + 1))
    for d in range(kd + 1):
        band[: n - d, d] = a[dofs[d:], dofs[: n - d]]
    return band


def band_product(band: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """(count, n) rows of vectors times the symmetric matrix whose lower band is band."""
    # Worked on the transpose, (n, count) C-contiguous: each diagonal's update is then one
    # pass over contiguous rows instead of count strided ones.
    vt = np.ascontiguousarray(vectors.T)
    out = vt * band[:, :1]
    for d in range(1, band.shape[1]):
        below = band[:-d, d:d + 1]  # A[j + d, j] for j < n - d
        out[d:] += vt[:-d] * below
        out[:-d] += vt[d:] * below
    return out.T


# No caller in the package: the reference batmodal._pinned is tested against, to the bit.
def sub_band(band: np.ndarray, dofs: np.ndarray) -> np.ndarray:
    """Lower band of A[dofs][:, dofs] (dofs ascending), A symmetric given by its lower band
    (band[j, d] = A[j + d, j]); as wide as band (leaving DOFs out narrows no entry past it)."""
    kd = band.shape[1] - 1
    n = len(dofs)
    out = np.zeros((n, kd + 1))
    for d in range(kd + 1):
        lo, hi = dofs[: n - d], dofs[d:]
        offset = hi - lo
        inside = offset <= kd
        out[: n - d, d][inside] = band[lo[inside], offset[inside]]
    return out


# No caller in the package (bat_modal solves its bands): the dense-pencil entry the tests
# drive band_eigenpairs and its dense fallbacks through, and batmodal._hoop_modes' reference.
def lowest_eigenpairs(k: np.ndarray, m: np.ndarray, count: int,
                      dofs: np.ndarray | None = None,
                      apart: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Lowest `count` eigenvalues ((rad/s)^2) and M-normalised vectors (n, count) of (k, m),
    or of the pencil's rows and columns dofs (n,), in that order, if dofs is given.

    apart: positions (into dofs) of DOFs that K and M couple to no other (see
    band_eigenpairs).
    """
    dofs = np.arange(k.shape[0]) if dofs is None else np.asarray(dofs, dtype=np.int64)
    n = len(dofs)
    if not 1 <= count <= n:
        raise ModelError(f"eigenpairs: count = {count} is not allowed: use 1 to {n}")
    alone = np.zeros(0, dtype=np.int64) if apart is None else np.asarray(apart, np.int64)
    rest = np.delete(np.arange(n), alone) if len(alone) else np.arange(n)
    coupled = dofs[rest]
    kd = max(half_bandwidth(k, coupled), half_bandwidth(m, coupled), 1)
    if len(coupled) < 2 or kd > DENSE_ABOVE * len(coupled):
        block = np.ix_(dofs, dofs)
        return _dense(k[block], m[block], count)
    values, vectors = band_eigenpairs(lower_band(k, kd, coupled), lower_band(m, kd, coupled),
                                      count, k[dofs[alone], dofs[alone]],
                                      m[dofs[alone], dofs[alone]])
    out = np.empty((n, count))
    out[rest], out[alone] = vectors[: len(rest)], vectors[len(rest):]
    return values, out


def band_eigenpairs(kband: np.ndarray, mband: np.ndarray, count: int,
                    apart_k: np.ndarray | None = None,
                    apart_m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Lowest `count` eigenvalues ((rad/s)^2) and M-normalised vectors (n + n_a, count) of
    the pencil whose lower bands (n, kd + 1) are kband, mband, with n_a DOFs after its n
    that K and M couple to no other (a barrel's shell modes), K and M apart_k, apart_m
    there: each of those is its own eigenpair, k / m with the vector 1 / sqrt(m) at its
    DOF, and the band is solved without them. Band diagonals that are zero in both are
    dropped first (the band is the pencil's own half-bandwidth).
    """
    apart_k = np.zeros(0) if apart_k is None else np.asarray(apart_k, dtype=float)
    apart_m = np.zeros(0) if apart_m is None else np.asarray(apart_m, dtype=float)
    nc, na = kband.shape[0], len(apart_k)
    if not 1 <= count <= nc + na:
        raise ModelError(f"eigenpairs: count = {count} is not allowed: use 1 to {nc + na}")
    used = [d for d in range(1, kband.shape[1]) if np.any(kband[:, d]) or np.any(mband[:, d])]
    kd = max(used, default=1)
    kband = np.ascontiguousarray(kband[:, : kd + 1])
    mband = np.ascontiguousarray(mband[:, : kd + 1])
    if nc < 2 or kd > DENSE_ABOVE * nc:
        return _dense(*_dense_pencil(kband, mband, apart_k, apart_m), count)
    values_alone = apart_k / apart_m
    order = np.argsort(values_alone, kind="stable")
    values_alone = values_alone[order]
    values = np.empty(nc)
    vectors = np.empty((count, nc))
    mvectors = np.empty((count, nc))
    info, made, orth, residual = banded_eigenpairs(kband, mband, _start(nc), values, vectors,
                                                   mvectors, values_alone)
    if info != 0:
        raise ModelError(f"banded eigenvalues: LAPACK info {info} (is the mass matrix "
                         "positive definite?)")
    if orth > ORTHOGONALITY or residual > RESIDUAL:
        return _dense(*_dense_pencil(kband, mband, apart_k, apart_m), count)
    if na == 0:  # then made == count
        return values[:made].copy(), vectors.T.copy()
    # Merge the two ascending sets as the kernel counted them (the band's first on a tie:
    # it comes first in merged, and the stable sort keeps it so); each vector goes straight
    # to its column.
    taken = count - made
    out = np.zeros((nc + na, count))
    merged = np.concatenate([values[:made], values_alone[:taken]])
    rank = np.argsort(merged, kind="stable")
    column = np.empty(count, dtype=np.int64)
    column[rank] = np.arange(count)
    out[:nc, column[:made]] = vectors[:made].T
    out[nc + order[:taken], column[made:]] = 1.0 / np.sqrt(apart_m[order[:taken]])
    return merged[rank], out


def _dense_pencil(kband: np.ndarray, mband: np.ndarray, apart_k: np.ndarray,
                  apart_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The dense K and M of band_eigenpairs' pencil (the apart DOFs last)."""
    nc, na = kband.shape[0], len(apart_k)
    out = []
    for band, alone in ((kband, apart_k), (mband, apart_m)):
        a = np.zeros((nc + na, nc + na))
        for d in range(band.shape[1]):
            rows = np.arange(nc - d)
            a[rows + d, rows] = a[rows, rows + d] = band[: nc - d, d]
        a[nc + np.arange(na), nc + np.arange(na)] = alone
        out.append(a)
    return out[0], out[1]


@lru_cache(maxsize=16)
def _start(n: int) -> np.ndarray:
    """Inverse iteration's fixed start (n,), read-only: the same pencil, the same vectors."""
    start = np.random.default_rng(_START_SEED).uniform(-1.0, 1.0, n)
    start.setflags(write=False)
    return start


def _dense(k: np.ndarray, m: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """lowest_eigenpairs by scipy's dense solver, with the band path's sign (each vector's
    largest component positive), so that neither path's vectors depend on which ran."""
    values, vectors = scipy.linalg.eigh(k, m, subset_by_index=(0, count - 1))
    big = np.abs(vectors).argmax(axis=0)
    vectors *= np.where(vectors[big, np.arange(count)] > 0.0, 1.0, -1.0)
    return values, vectors
