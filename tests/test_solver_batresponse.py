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
