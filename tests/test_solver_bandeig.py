"""The banded eigen-solver (solver/bandeig.py) against scipy's dense one, on the bats' pencils.

A backward-stable solver of a symmetric-definite pencil finds each eigenvalue to within
c eps lambda_max (absolute: the pencil's rounding is relative to its largest entries), and
a vector to within c eps lambda_max / gap of its neighbours' eigenvalues, with c of order
n. Both scipy's eigh and the band solver are such solvers, so they are held to each other
at those bounds with c = 64 (n ~ 200: the bound's usual sqrt(n) to n); the measured
differences are 0.1-0.3 eps lambda_max in the values and ~1e-12 of the largest component
in the vectors.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

from solver import bandeig
from solver.bandeig import ORTHOGONALITY, RESIDUAL, lower_band, lowest_eigenpairs
from solver.bandeig_kernels import (
    band_lu,
    band_matvec,
    band_solve,
    half_bandwidth,
    pencil_checks,
)
from solver.bat import load_bat
from solver.batmodal import _bat_modal, bat_modal
from solver.errors import ModelError
from solver.grip import rubber_grips

EPS = np.finfo(float).eps
C = 64.0  # the bound's constant, n ~ 200 (see the module docstring)


def _cases() -> dict[str, tuple]:
    """(bat, grip) of each kind of pencil: solid, shell barrel, ring hoop, gripped pivot."""
    return {
        "ash": (load_bat("ash"), None),
        "aluminum-shell": (load_bat("aluminum"), None),
        "aluminum-ring": (replace(load_bat("aluminum"), barrel_model="ring"), None),
        "ash-gripped": (load_bat("ash"), rubber_grips()),
    }


def _pencil(modal) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    free = modal.free
    return modal.K_full[np.ix_(free, free)], modal.M_full[np.ix_(free, free)]


def _check_against_dense(k: np.ndarray, m: np.ndarray, vals: np.ndarray,
                         vecs: np.ndarray, skip_rigid: bool) -> None:
    """vals, vecs agree with scipy's eigh at the backward-error bounds; vecs M-orthonormal."""
    count = len(vals)
    ref_vals, ref_vecs = scipy.linalg.eigh(k, m, subset_by_index=(0, count - 1))
    lam_max = scipy.linalg.eigh(k, m, eigvals_only=True, subset_by_index=(len(k) - 1,) * 2)[0]
    assert np.max(np.abs(vals - ref_vals)) <= C * EPS * lam_max
    gram = vecs.T @ m @ vecs
    assert np.max(np.abs(gram - np.eye(count))) <= ORTHOGONALITY
    first = 1 if skip_rigid else 0  # the rigid mode's vector is replaced by the exact one
    for i in range(first, count):
        gap = np.min(np.abs(np.delete(ref_vals, i) - ref_vals[i]))
        sign = np.sign(ref_vecs[:, i] @ m @ vecs[:, i])  # each solver picks its own sign
        scale = np.max(np.abs(ref_vecs[:, i]))
        err = np.max(np.abs(sign * vecs[:, i] - ref_vecs[:, i])) / scale
        if gap > 0.0:  # a repeated eigenvalue's vectors are any basis of its space
            assert err <= C * EPS * lam_max / gap, (i, err)


@pytest.mark.parametrize("name", list(_cases()))
def test_bat_modes_match_the_dense_solver(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """bat_modal's frequencies and shapes, solved on the band (no dense fallback), are
    eigh's on the same pencil."""
    bat, grip = _cases()[name]

    def no_dense(*args: object) -> None:
        raise AssertionError("the bat's pencil went to the dense solver")

    monkeypatch.setattr(bandeig, "_dense", no_dense)
    modal = _bat_modal.__wrapped__(bat, 0.7, 60, 96, grip)  # built afresh, not cached
    k, m = _pencil(modal)
    vals = modal.omega**2
    if grip is None:
        vals = vals.copy()
        # The pinned pencil's lowest eigenvalue is the rigid rotation, 0 to rounding; the
        # model states it as exactly 0.
        vals[0] = scipy.linalg.eigh(k, m, eigvals_only=True, subset_by_index=(0, 0))[0]
    _check_against_dense(k, m, vals, modal.shapes, skip_rigid=grip is None)


def test_the_ring_hoop_couples_only_to_the_contact() -> None:
    """The beam's band is 3 (2-node elements, 2 DOFs a node); the hoop's DOF (the last)
    couples to w at the contact alone, which is why bat_modal solves it beside that DOF
    (test_bat_modes_match_the_dense_solver holds the ring bat to the band path)."""
    modal = bat_modal(replace(load_bat("aluminum"), barrel_model="ring"), 0.7)
    k, m = _pencil(modal)
    every = np.arange(modal.beam.K.shape[0])
    assert half_bandwidth(modal.beam.K, every) == half_bandwidth(modal.beam.M, every) == 3
    w_contact = int(np.searchsorted(modal.free, 2 * modal.impact_node))
    for a in (k, m):
        assert set(np.flatnonzero(a[-1])) == {w_contact, len(k) - 1}


def test_repeated_eigenvalues_go_to_the_dense_solver(monkeypatch: pytest.MonkeyPatch) -> None:
    """Two uncoupled DOFs of the same frequency: inverse iteration would give one vector
    twice; the result must still be the pencil's M-orthonormal eigenpairs."""
    modal = bat_modal(load_bat("ash"), 0.7)
    kb, mb = _pencil(modal)
    n = len(kb)
    k = np.zeros((n + 2, n + 2))
    m = np.zeros((n + 2, n + 2))
    k[:n, :n], m[:n, :n] = kb, mb
    lam = 0.5 * (modal.omega[5] ** 2 + modal.omega[6] ** 2)  # inside the wanted range
    for j in (n, n + 1):
        m[j, j] = 0.01  # kg, a shell mode's order
        k[j, j] = 0.01 * lam
    calls = _counting_dense(monkeypatch)
    vals, vecs = lowest_eigenpairs(k, m, 20)
    assert calls == [1]
    _check_against_dense(k, m, vals, vecs, skip_rigid=False)
    lam_max = scipy.linalg.eigh(k, m, eigvals_only=True, subset_by_index=(n + 1, n + 1))[0]
    assert np.sum(np.abs(vals - lam) <= C * EPS * lam_max) == 2


def _counting_dense(monkeypatch: pytest.MonkeyPatch) -> list:
    """Make bandeig._dense count its calls; the list it appends to."""
    calls: list = []
    dense = bandeig._dense
    monkeypatch.setattr(bandeig, "_dense", lambda *a: calls.append(1) or dense(*a))
    return calls


def test_a_wide_band_is_solved_dense(monkeypatch: pytest.MonkeyPatch) -> None:
    """A full pencil (no band) goes to the dense solver and gets its lowest eigenpairs."""
    rng = np.random.default_rng(3)
    a = rng.standard_normal((12, 12))
    k = a @ a.T
    m = np.eye(12) + 0.1 * np.ones((12, 12))
    calls = _counting_dense(monkeypatch)
    vals, vecs = lowest_eigenpairs(k, m, 4)
    assert calls == [1]
    _check_against_dense(k, m, vals, vecs, skip_rigid=False)


def test_a_vector_carrying_an_unreturned_mode_goes_to_the_dense_solver(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The last returned vector given a 1e-8 share of the first mode not returned: still
    M-orthonormal to 1e-16 (so the orthogonality check passes it), but its residual is
    1e-8 (lambda_21 - lambda_20) |M v|, far above 64 eps lambda_max |M v|."""
    k, m = _pencil(bat_modal(load_bat("ash"), 0.7))
    _, exact = scipy.linalg.eigh(k, m, subset_by_index=(20, 20))
    kernel = bandeig.banded_eigenpairs

    def contaminated(kband, mband, start, values, vectors, mvectors, others):  # noqa: ANN001, ANN202
        info, made, _, _ = kernel(kband, mband, start, values, vectors, mvectors, others)
        vectors[made - 1] += 1e-8 * exact[:, 0]
        mvectors[made - 1] = m @ vectors[made - 1]
        orth, residual = pencil_checks(kband, values[:made], vectors[:made], mvectors[:made],
                                       values[-1])
        assert orth <= ORTHOGONALITY and residual > RESIDUAL  # as the docstring says
        return info, made, orth, residual

    monkeypatch.setattr(bandeig, "banded_eigenpairs", contaminated)
    calls = _counting_dense(monkeypatch)
    vals, vecs = lowest_eigenpairs(k, m, 20)
    assert calls == [1]
    _check_against_dense(k, m, vals, vecs, skip_rigid=False)


def test_lower_band_packs_the_diagonals() -> None:
    """band[j, d] = a[j + d, j]; zero past the matrix's end."""
    a = np.arange(16.0).reshape(4, 4)
    a = a + a.T
    band = lower_band(a, 1)
    assert band[:, 0].tolist() == np.diag(a).tolist()
    assert band[:3, 1].tolist() == np.diag(a, -1).tolist()
    assert band[3, 1] == 0.0


@pytest.mark.parametrize("count", [0, 5])
def test_a_count_outside_the_pencil_is_refused(count: int) -> None:
    """count must be 1..n: one clear error naming the value, not a short result."""
    with pytest.raises(ModelError, match=f"count = {count} is not allowed"):
        lowest_eigenpairs(np.eye(4), np.eye(4), count)


def test_dofs_solved_apart_are_merged_in_order(monkeypatch: pytest.MonkeyPatch) -> None:
    """Two DOFs coupled to nothing (a shell mode's kind), one inside the wanted range and
    one above it, solved apart: the result is still the pencil's lowest eigenpairs (eigh's
    on the whole pencil), the one inside is its exact pair (k/m, 1/sqrt(m) at its DOF, 0
    elsewhere), the one above is left out, and the band path served (no dense fallback)."""
    kb, mb = _pencil(bat_modal(load_bat("ash"), 0.7))
    n = len(kb)
    k = np.zeros((n + 2, n + 2))
    m = np.zeros((n + 2, n + 2))
    k[1:n + 1, 1:n + 1], m[1:n + 1, 1:n + 1] = kb, mb  # one apart DOF first, one last
    vals_b = scipy.linalg.eigh(kb, mb, eigvals_only=True, subset_by_index=(0, 20))
    inside, above = 0.5 * (vals_b[7] + vals_b[8]), 2.0 * vals_b[20]
    k[0, 0], m[0, 0] = 0.02 * inside, 0.02
    k[-1, -1], m[-1, -1] = 0.01 * above, 0.01
    calls = _counting_dense(monkeypatch)
    vals, vecs = lowest_eigenpairs(k, m, 20, apart=np.array([0, n + 1]))
    assert calls == []
    _check_against_dense(k, m, vals, vecs, skip_rigid=False)
    j = int(np.flatnonzero(vecs[0])[0])
    assert j == 8 and vals[j] == 0.02 * inside / 0.02
    assert vecs[0, j] == 1.0 / np.sqrt(0.02) and np.count_nonzero(vecs[:, j]) == 1
    assert not np.any(vecs[-1])


def test_band_product_is_the_dense_product() -> None:
    """band_product (the residual check's K v) against numpy's dense product: the same sums
    in another order, so equal to rounding, 1e-14 of the largest term's scale."""
    k, _ = _pencil(bat_modal(load_bat("ash"), 0.7))
    v = np.random.default_rng(5).standard_normal((6, len(k)))
    got = bandeig.band_product(lower_band(k, 3), v)
    assert np.max(np.abs(got - v @ k)) <= 1e-14 * np.max(np.abs(k)) * np.max(np.abs(v))


def test_band_kernels_sum_in_the_column_sweeps_order() -> None:
    """band_matvec and band_solve's back substitution go row by row with a register sum; the
    terms are taken in the order the column sweeps (dgbtf2/dgbtrs-style, as they were
    written before) add them, so the results are the sweeps' to the bit."""
    k, m = _pencil(bat_modal(load_bat("ash"), 0.7))
    n, kd = len(k), 3
    band = lower_band(m, kd)
    x = np.random.default_rng(6).standard_normal(n)
    sweep = band[:, 0] * x
    for j in range(n):
        for d in range(1, min(kd + 1, n - j)):
            sweep[j + d] += band[j, d] * x[j]
            sweep[j] += band[j, d] * x[j + d]
    out = np.empty(n)
    band_matvec(band, x, out)
    assert np.array_equal(out, sweep)
    # A factored shifted pencil, solved by the kernel and by the column sweep.
    shift = 0.3 * bat_modal(load_bat("ash"), 0.7).omega[5] ** 2
    g = np.zeros((n, 3 * kd + 1))
    kband = lower_band(k, kd)
    for j in range(n):
        for d in range(min(kd + 1, n - j)):
            g[j, 2 * kd + d] = g[j + d, 2 * kd - d] = kband[j, d] - shift * band[j, d]
    ipiv = np.empty(n, np.int32)
    band_lu(g, kd, ipiv, 1e-300)
    b = np.random.default_rng(7).standard_normal(n)
    ref = b.copy()
    diag = 2 * kd
    for j in range(n - 1):
        p = ipiv[j]
        ref[p], ref[j] = ref[j], ref[p]
        for i in range(1, min(kd, n - 1 - j) + 1):
            ref[j + i] -= g[j, diag + i] * ref[j]
    for j in range(n - 1, -1, -1):
        ref[j] /= g[j, diag]
        for i in range(1, min(diag, j) + 1):
            ref[j - i] -= g[j, diag - i] * ref[j]
    band_solve(g, ipiv, kd, b)
    assert np.array_equal(b, ref)


def _chain(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A fixed-free chain of n unit springs and masses: K tridiagonal, M the identity."""
    k = 2.0 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)
    k[-1, -1] = 1.0
    return k, np.eye(n)


@pytest.mark.parametrize("where", ["above", "below"])
def test_apart_dofs_at_either_end_of_the_spectrum(where: str) -> None:
    """Apart DOFs above every band eigenvalue with all pairs asked for (the merge runs past
    the band's last value), and one below all of them with one pair asked for (the band
    makes no vector): both still the pencil's lowest pairs, as eigh gives them."""
    n = 20
    kb, mb = _chain(n)
    k = np.zeros((n + 2, n + 2))
    m = np.zeros((n + 2, n + 2))
    k[:n, :n], m[:n, :n] = kb, mb
    top = 4.0  # the chain's eigenvalues lie in (0, 4)
    apart_k = (2.0 * top, 3.0 * top) if where == "above" else (1e-3, 3.0 * top)
    k[n, n], k[n + 1, n + 1] = apart_k
    m[n, n] = m[n + 1, n + 1] = 1.0
    count = n + 2 if where == "above" else 1
    vals, vecs = lowest_eigenpairs(k, m, count, apart=np.array([n, n + 1]))
    ref = scipy.linalg.eigh(k, m, eigvals_only=True)[:count]
    assert np.allclose(vals, ref, rtol=1e-12, atol=1e-12)  # eigh's own error, ~1e-15 here
    assert np.allclose(vecs.T @ m @ vecs, np.eye(count), atol=1e-12)


def test_pencil_checks_measure_what_numpy_measures() -> None:
    """The kernel's two checks against the same figures from numpy's dense products, on
    perturbed vectors (a 1e-9 share of a neighbour, so both figures are far from 0): equal
    to rounding. The Gram entries are O(1) sums of ~200 terms (their order differs: 1e-14
    absolute, against figures of ~1e-9); a residual is the difference of K v and lambda M v,
    each summed in another order and rounded by a few eps of terms up to ~lambda_max |M v|:
    a few of the ratio's units (eps lambda_max |M v|) apart, held to RESIDUAL's 64."""
    k, m = _pencil(bat_modal(load_bat("ash"), 0.7))
    vals, vecs = scipy.linalg.eigh(k, m, subset_by_index=(0, 9))
    vecs[:, 4] += 1e-9 * vecs[:, 5]
    lam_max = 2.0 * vals[-1]  # any scale: the ratio is linear in 1 / lam_max
    v = np.ascontiguousarray(vecs.T)
    mv = v @ m
    orth, residual = pencil_checks(lower_band(k, 3), vals, v, mv, lam_max)
    assert abs(orth - np.max(np.abs(v @ mv.T - np.eye(10)))) <= 1e-14
    ratio = (np.abs(v @ k - vals[:, None] * mv).max(axis=1)
             / (EPS * lam_max * np.abs(mv).max(axis=1)))
    assert residual == pytest.approx(ratio.max(), abs=RESIDUAL)
    assert orth > 1e-10 and residual > RESIDUAL  # the perturbation is what both see
