"""Herrmann-Peterson recursion against the exact hereditary integral of Eq 1."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from solver.ball import load_ball
from solver.viscoelastic import maxwell_coefficients, maxwell_update, shear_stress_history

BALL = load_ball("traditional")  # G0 31, Ginf 10 MPa, beta 11000 /s (Table 3)
G0, GINF, BETA = BALL.G0_Pa, BALL.Ginf_Pa, BALL.beta_per_s
G1 = G0 - GINF


def arm_ramp_exact(t: np.ndarray, rate: float, t_ramp: float) -> np.ndarray:
    """Closed-form arm strain h = int exp(-beta (t - tau)) de/dtau dtau for ramp then hold."""
    rising = rate * (1.0 - np.exp(-BETA * np.minimum(t, t_ramp))) / BETA
    return np.where(t <= t_ramp, rising, rising * np.exp(-BETA * (t - t_ramp)))


def test_ramp_then_hold_is_exact() -> None:
    # The recursion integrates a constant strain rate over each step exactly, so for a
    # piecewise-linear history with its kink on a sample it must match to round-off.
    dt, t_ramp, e_max = 2e-6, 0.2e-3, 0.05
    t = np.arange(0, 1.0e-3, dt)
    strain = np.minimum(t / t_ramp, 1.0) * e_max
    got = shear_stress_history(strain, dt, G0, GINF, BETA)
    want = 2 * GINF * strain + 2 * G1 * arm_ramp_exact(t, e_max / t_ramp, t_ramp)
    assert np.max(np.abs(got - want)) < 1e-9 * 2 * G0 * e_max
    # During the hold the stress relaxes toward 2 Ginf e with the time constant 1/beta.
    hold = t > t_ramp + 5 / BETA
    assert got[hold] == pytest.approx(2 * GINF * e_max, rel=2 * math.exp(-5) * G1 / GINF)


def sine_exact(t: np.ndarray, e0: float, omega: float) -> np.ndarray:
    """Closed-form stress for e = e0 sin(omega t) from t = 0."""
    arm = (
        e0
        * omega
        * (BETA * np.cos(omega * t) + omega * np.sin(omega * t) - BETA * np.exp(-BETA * t))
        / (BETA**2 + omega**2)
    )
    return 2 * GINF * e0 * np.sin(omega * t) + 2 * G1 * arm


@pytest.mark.parametrize("steps_per_period", [50, 100, 400])
def test_sine_within_interpolation_bound(steps_per_period: int) -> None:
    # The recursion is exact for the piecewise-linear interpolant of e. By parts,
    # h[e] - h[e_lin] = -beta int exp(-beta(t-tau)) (e - e_lin) dtau at the samples, so
    # |error| <= 2 G1 max|e - e_lin| = 2 G1 e0 (omega dt)^2 / 8.
    omega = 2 * math.pi * 1000.0  # 1 kHz, a contact-time scale
    dt = 2 * math.pi / omega / steps_per_period
    e0 = 0.02
    t = np.arange(0, 3e-3, dt)
    got = shear_stress_history(e0 * np.sin(omega * t), dt, G0, GINF, BETA)
    bound = 2 * G1 * e0 * (omega * dt) ** 2 / 8
    err = np.max(np.abs(got - sine_exact(t, e0, omega)))
    assert err <= bound
    # ... and the error really is second order, not merely inside a loose bound.
    assert err > 0.05 * bound


def test_smooth_history_against_quadrature() -> None:
    # A non-polynomial strain pulse, e = e0 (t/tau)^2 exp(-t/tau): s(t) = 2 int G(t-s) e'(s) ds
    # by adaptive quadrature with Ball.shear_modulus, independent of the recursion's algebra.
    e0, tau, dt = 0.1, 0.1e-3, 0.5e-6
    t = np.arange(0, 0.8e-3, dt)

    def rate(s: float) -> float:
        return e0 * (2 * s / tau**2 - s**2 / tau**3) * math.exp(-s / tau)

    got = shear_stress_history(e0 * (t / tau) ** 2 * np.exp(-t / tau), dt, G0, GINF, BETA)
    for k in range(0, t.size, 160):
        want, _ = quad(lambda s, tk=t[k]: 2 * BALL.shear_modulus(tk - s) * rate(s), 0, t[k])
        # Bound as above: max|e''| dt^2 / 8 with |e''| <= 2 e0 / tau^2, times 2 G1.
        assert abs(got[k] - want) <= 2 * G1 * 2 * e0 / tau**2 * dt**2 / 8 + 1e-9 * G0 * e0


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-0.01, 0.01), min_size=1, max_size=30), st.floats(1e-7, 1e-4))
def test_random_piecewise_linear_histories_are_exact(increments: list[float], dt: float) -> None:
    # Superposition of exact ramp responses: each step's increment de, spread uniformly over
    # its step, contributes de (1 - exp(-beta dt)) / (beta dt) exp(-beta (t_n - t_k)).
    strain = np.concatenate([[0.0], np.cumsum(increments)])
    got = shear_stress_history(strain, dt, G0, GINF, BETA)
    n = strain.size - 1
    weights = (1 - math.exp(-BETA * dt)) / (BETA * dt)
    arm = sum(increments[k] * weights * math.exp(-BETA * dt * (n - 1 - k)) for k in range(n))
    want = 2 * GINF * strain[-1] + 2 * G1 * arm
    assert got[-1] == pytest.approx(want, abs=1e-12 * G0 * (1 + sum(map(abs, increments))))


def test_coefficients_continuous_across_series_switch() -> None:
    # phi switches from its series to the closed form at beta dt = 1e-5; the two must agree.
    below = maxwell_coefficients(1.0, 1e-5 * (1 - 1e-9))
    above = maxwell_coefficients(1.0, 1e-5 * (1 + 1e-9))
    assert below[1] == pytest.approx(above[1], rel=1e-12)
    assert maxwell_coefficients(BETA, 0.0) == (1.0, 1.0)
    decay, phi = maxwell_coefficients(BETA, 1e-4)
    assert maxwell_update(0.0, 1.0, decay, phi) == pytest.approx((1 - math.exp(-1.1)) / 1.1)
