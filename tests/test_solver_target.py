"""The modal target: constructors, validation, exact per-step integration of the modes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.ballfe_kernels import modal_advance, modal_coefficients
from solver.errors import ModelError
from solver.target import ModalTarget, free_mass, rigid_wall


def test_rigid_wall_and_free_mass() -> None:
    wall = rigid_wall()
    assert wall.n_modes == 0 and wall.w0_m == 0.0 and wall.wd0_m_s == 0.0
    mass = free_mass(2.0, velocity_m_s=3.0)
    assert mass.n_modes == 1 and bool(mass.rigid[0])
    assert mass.wd0_m_s == pytest.approx(3.0)
    rigid, vib = mass.energies(mass.q0, mass.qd0)
    assert rigid == pytest.approx(0.5 * 2.0 * 3.0**2) and vib == 0.0


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_free_mass_rejects_impossible_mass(bad: float) -> None:
    with pytest.raises(ModelError, match="target mass"):
        free_mass(bad)


def test_modal_target_validation() -> None:
    with pytest.raises(ModelError, match="phi has 2 entries"):
        ModalTarget(np.ones(3), np.ones(2), np.zeros(3), np.zeros(3), np.zeros(3, bool))
    with pytest.raises(ModelError, match="rigid-body mode"):
        ModalTarget(np.ones(1), np.ones(1), np.zeros(1), np.zeros(1), np.ones(1, bool))
    with pytest.raises(ModelError, match=">= 0"):
        ModalTarget(-np.ones(1), np.ones(1), np.zeros(1), np.zeros(1), np.zeros(1, bool))
    t = ModalTarget([100.0], [1.0], [0.0], [0.0], [False])
    assert t.omega_rad_s.dtype == np.float64 and t.omega_rad_s.flags.c_contiguous


@pytest.mark.parametrize("omega", [0.0, 1e-6, 2 * math.pi * 200.0, 2 * math.pi * 40e3])
def test_modal_step_is_the_exact_solution(omega: float) -> None:
    # q'' + w^2 q = -phi F with F constant: the closed form, for slow and for modes far
    # stiffer than the step (w dt = 0.25 at 40 kHz and dt = 1 us), to round-off.
    phi, force, h = 0.7, 1500.0, 1e-6
    q0, qd0 = 2e-4, -0.3
    c, s, c2, c22, k21 = (np.empty(1) for _ in range(5))
    modal_coefficients(np.array([omega]), np.zeros(1), h, c, s, c2, c22, k21)
    q, qd = np.empty(1), np.empty(1)
    w, wd = modal_advance(np.array([omega]), np.array([phi]), np.array([q0]), np.array([qd0]),
                          force, c, s, c2, c22, k21, q, qd)
    g = -phi * force
    if omega * h < 1e-4:
        # The closed form below cancels catastrophically here; the exact answer differs from
        # the rigid-body one by (w h)^2 relative, 1e-24 at w = 1e-6.
        want_q, want_qd = q0 + qd0 * h + 0.5 * g * h * h, qd0 + g * h
    else:
        qp = g / omega**2
        want_q = qp + (q0 - qp) * math.cos(omega * h) + qd0 / omega * math.sin(omega * h)
        want_qd = -(q0 - qp) * omega * math.sin(omega * h) + qd0 * math.cos(omega * h)
    assert q[0] == pytest.approx(want_q, rel=1e-12)
    assert qd[0] == pytest.approx(want_qd, rel=1e-12)
    assert (w, wd) == pytest.approx((phi * q[0], phi * qd[0]))


def test_with_rates_replaces_only_the_rates() -> None:
    # A swing sets new modal rates on an already validated target: those are checked (their
    # count and finiteness) and copied; the rest is the same read-only arrays.
    base = free_mass(2.0, 0.0)
    moved = base.with_rates(np.array([3.0]))
    assert moved.qd0.tolist() == [3.0] and base.qd0.tolist() == [0.0]
    assert moved.omega_rad_s is base.omega_rad_s and moved.phi is base.phi
    assert not moved.qd0.flags.writeable
    assert moved.wd0_m_s == pytest.approx(3.0 / np.sqrt(2.0), rel=1e-15)
    with pytest.raises(ModelError, match="qd0 has 2 entries"):
        base.with_rates(np.zeros(2))
    with pytest.raises(ModelError, match="non-finite"):
        base.with_rates(np.array([np.nan]))
    # The start energies are each target's own, not carried over from the one it came from.
    assert base.initial_energies == (0.0, 0.0)
    assert moved.initial_energies == (4.5, 0.0)  # 1/2 (3 sqrt(kg) m/s)^2
