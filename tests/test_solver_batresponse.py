"""The bat's response to a prescribed force: slow-force limits against rigid-body statics."""

from __future__ import annotations

import numpy as np
import pytest

from solver.bat import load_bat
from solver.batmodal import bat_modal, swing_omega
from solver.batresponse import bat_response
from solver.inertia import mass_properties
from solver.section import bat_quadrature, section


def half_sine(peak: float, duration: float, n: int = 4001) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, duration, n)
    return t, peak * np.sin(np.pi * t / duration)


@pytest.mark.parametrize("loc", [0.55, 0.70, 0.80])
def test_slow_force_pivot_reaction_is_rigid_body(loc: float) -> None:
    # A force much slower than the first mode (117 Hz pinned, period 8.5 ms; here 200 ms)
    # makes the bat respond as a rigid pendulum: R = F (1 - M a r / I), zero at the COP.
    # 2 % of the force: the quasi-static residual vibration is O((T1/T)^2) ~ 0.2 %.
    bat = load_bat("ash")
    mp = mass_properties(bat)
    modal = bat_modal(bat, loc)
    t, f = half_sine(1000.0, 0.2)
    r = loc - bat.pivot_m
    a = mp.cg_m - bat.pivot_m
    expected = f * (1.0 - mp.mass_kg * a * r / mp.moi_pivot_kgm2)
    got = bat_response(modal, 0.0, t, f).pivot_reaction_N
    assert np.max(np.abs(got - expected)) < 0.02 * 1000.0


def test_rigid_mode_carries_the_angular_impulse() -> None:
    # The angular impulse r * int F dt goes into the rigid rotation: d omega = r J / I.
    bat = load_bat("ash")
    modal = bat_modal(bat, 0.70)
    t, f = half_sine(10000.0, 0.001)
    omega1 = swing_omega(bat, 22.0)
    resp = bat_response(modal, omega1, t, f)
    impulse = np.trapezoid(f, t)
    d_omega = 0.625 * impulse / modal.moi_kgm2
    assert modal.omega_of(resp.qd_final) == pytest.approx(omega1 - d_omega, rel=1e-6)


def test_slow_force_bending_moment_matches_statics() -> None:
    # Rigid pinned bat under a slow force F at r: angular acceleration alpha = F r / I and
    # the section at s < r carries M(s) = F (r - s) - int_s^L rhoA alpha (x - xp)(x - s) dx.
    # The peak stress at s is that moment times E r_out / EI; 3 % (quasi-static residual
    # and the averaging of element end moments).
    bat = load_bat("ash")
    mp = mass_properties(bat)
    loc = 0.60
    modal = bat_modal(bat, loc)
    t, f = half_sine(1000.0, 0.2)
    resp = bat_response(modal, 0.0, t, f)
    xp = bat.pivot_m
    alpha = 1000.0 * (loc - xp) / mp.moi_pivot_kgm2
    s = 0.40
    xq, wq = bat_quadrature(bat, s, bat.length_m)
    inertia_moment = float(np.sum(wq * section(bat, xq).rhoA * alpha * (xq - xp) * (xq - s)))
    m_s = 1000.0 * (loc - s) - inertia_moment
    sec = section(bat, np.array([s]))
    expected = abs(m_s) * bat.material.E1 * sec.r_outer[0] / sec.EI[0]
    i = int(np.argmin(np.abs(resp.x_m - s)))
    assert resp.x_m[i] == pytest.approx(s, abs=0.005)
    assert resp.peak_stress_Pa[i] == pytest.approx(expected, rel=0.03)


def _history_response(modal, omega1: float, t: np.ndarray, f: np.ndarray) -> dict:  # noqa: ANN001
    """The pinned response the way bat_response computed it before it was fused: the whole
    modal history stored (the same exact steps, sample by sample), then numpy's maps."""
    from solver.ballfe_kernels import modal_advance, modal_coefficients
    from solver.batresponse import response_maps
    from solver.batresponse_kernels import H_REUSE

    target = modal.target(omega1)
    nm = len(modal.omega)
    q = np.empty((len(t), nm))
    qd = np.empty_like(q)
    q[0], qd[0] = target.q0, target.qd0
    coef = [np.empty(nm) for _ in range(5)]
    h_made = -1.0
    for i in range(1, len(t)):
        h = t[i] - t[i - 1]
        if abs(h - h_made) > H_REUSE * h:
            h_made = h
            modal_coefficients(target.omega_rad_s, target.zeta, h, *coef)
        modal_advance(target.omega_rad_s, target.phi, q[i - 1], qd[i - 1],
                      0.5 * (f[i - 1] + f[i]), *coef, q[i], qd[i])
    maps = response_maps(modal)
    qdd = -(modal.omega**2) * q - 2.0 * target.zeta * modal.omega * qd - np.outer(f, target.phi)
    w = q @ target.phi
    rate = qd**2 @ (2.0 * target.zeta * modal.omega)
    return {"reaction": q @ maps.pivot_q + qdd @ maps.pivot_qdd,
            "stress": np.abs(q @ maps.stress_q.T).max(axis=0),
            "core": np.abs(q @ maps.core_stress_q.T).max(axis=0),
            "q": q[-1], "qd": qd[-1],
            "work": float(-(0.5 * (f[1:] + f[:-1])) @ np.diff(w)),
            "structural": float(np.sum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t)))}


@pytest.mark.parametrize("name", ["ash", "aluminum", "reinforced-braided"])
def test_fused_response_is_the_stored_history(name: str) -> None:
    # The one-pass kernel (blocks of stress products, sums reordered) against the stored
    # history: the same steps, so the states agree to the bit; the maps and sums are
    # reordered, 1e-12 relative is 1e4 ulp of room for that and nothing a wrong sign, a
    # sample off by one or a lost block would stay within. Non-uniform steps (as the FE
    # ball's), a block boundary (BLOCK) crossed several times, the shell modes' damping
    # (aluminum) and a sleeve's core stress (braided) are all in.
    from solver.batresponse_kernels import BLOCK

    bat = load_bat(name)
    modal = bat_modal(bat, 0.68)
    omega1 = swing_omega(bat, 22.0)
    h = np.where(np.arange(3 * BLOCK + 7) < BLOCK, 0.9e-6, 5e-6)
    t = np.concatenate([[0.0], np.cumsum(h)])
    f = np.where(t < 6e-4, 8000.0 * np.sin(np.pi * t / 6e-4), 0.0)
    old = _history_response(modal, omega1, t, f)
    new = bat_response(modal, omega1, t, f)
    assert np.array_equal(new.q_final, old["q"]) and np.array_equal(new.qd_final, old["qd"])
    scale = np.max(np.abs(old["reaction"]))
    assert np.max(np.abs(new.pivot_reaction_N - old["reaction"])) <= 1e-12 * scale
    # The kernel's running peak is the history's maximum, exactly (no arithmetic in it).
    assert new.pivot_reaction_max_N == np.max(np.abs(new.pivot_reaction_N))
    np.testing.assert_allclose(new.peak_stress_Pa, old["stress"], rtol=1e-12)
    core = old["core"] if bat.sleeves else old["stress"]
    np.testing.assert_allclose(new.peak_core_stress_Pa, core, rtol=1e-12)
    assert new.energy["work_by_ball_J"] == pytest.approx(old["work"], rel=1e-12)
    structural = new.energy["dissipated_structural_J"]
    if name == "aluminum":
        assert structural > 0.0 and structural == pytest.approx(old["structural"], rel=1e-12)
    else:
        assert structural == 0.0


def test_swing_target_is_the_models_target() -> None:
    # The target made from the model's cached target at rest is the one BatModal.target
    # makes, to the bit: the FE run sees the same inputs either way.
    from solver.batresponse import swing_target

    bat = load_bat("aluminum")
    modal = bat_modal(bat, 0.70)
    omega1 = swing_omega(bat, 24.0)
    a, b = swing_target(modal, omega1), modal.target(omega1)
    for field in ("omega_rad_s", "phi", "q0", "qd0", "rigid", "zeta"):
        x, y = getattr(a, field), getattr(b, field)
        assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), field
        assert not x.flags.writeable and x.flags.c_contiguous, field
    assert a.initial_energies == b.initial_energies


def test_swings_are_kept_per_rate_by_their_bits() -> None:
    # A repeated rate reuses its target; -0.0 is not 0.0 (its rate's sign would differ in
    # the last place of a product); only SWINGS_KEPT rates stay, the oldest dropped first.
    from solver.batresponse import SWINGS_KEPT, swing_target

    modal = bat_modal(load_bat("ash"), 0.6321)
    first = swing_target(modal, 30.0)
    assert swing_target(modal, 30.0) is first
    assert np.signbit(swing_target(modal, -0.0).qd0[0])
    assert not np.signbit(swing_target(modal, 0.0).qd0[0])
    for k in range(SWINGS_KEPT):
        swing_target(modal, 31.0 + k)
    assert swing_target(modal, 30.0) is not first
    assert np.array_equal(swing_target(modal, 30.0).qd0, first.qd0)


@pytest.mark.parametrize("rigid_first", [True, False])
def test_mode_energies_are_the_masked_sums(rigid_first: bool) -> None:
    # The view-sum path (one rigid mode, mode 0) and the masked path give the masked
    # sums to the bit: the same values summed in the same order.
    from solver.batresponse import mode_energies

    modal = bat_modal(load_bat("aluminum"), 0.7123)
    rng = np.random.default_rng(3)
    q, qd = rng.standard_normal((2, len(modal.omega)))
    e = 0.5 * qd**2 + 0.5 * (modal.omega * q) ** 2
    rigid = modal.omega == 0.0
    if not rigid_first:
        modal.derived["rigid_first"] = False  # the general path on the same model
    assert mode_energies(modal, q, qd) == (float(e[rigid].sum()), float(e[~rigid].sum()))


@pytest.mark.parametrize("name", ["ash", "reinforced", "reinforced-braided", "aluminum"])
def test_stress_maps_fibre_factors_are_the_locations_own(name: str) -> None:
    """The response maps take the fibre factors at the uniform mesh's nodes from the bat's
    cache and compute only the location's node: the same, to the bit, as the factors made
    at every node of the location's mesh (the reinforced bat's sleeve gives the outermost
    layer its own modulus and radius; the braided sleeve's vary along it; EI is summed as
    section() sums it, without the section's other properties)."""
    from solver.batresponse import moment_matrix, outer_fibre_factor, response_maps

    modal = bat_modal(load_bat(name), 0.6123)
    maps = response_maps(modal)
    assert response_maps(modal) is maps  # kept with the model
    full = np.zeros((modal.K_full.shape[0], len(modal.omega)))
    full[modal.free] = modal.shapes
    mom = moment_matrix(modal) @ full[: modal.beam.K.shape[0]]
    assert np.array_equal(maps.stress_q, mom * outer_fibre_factor(modal)[:, None])
    assert np.array_equal(maps.core_stress_q, mom * outer_fibre_factor(modal, 0)[:, None])
