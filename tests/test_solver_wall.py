"""Ball on the rigid load cell and on a free mass: ledger, COR, the paper's speeds."""

from __future__ import annotations

import math

import pytest

from solver.ball import load_ball
from solver.errors import ModelError
from solver.wall import wall_impact

TRADITIONAL = load_ball("traditional")
SYNTHETIC = load_ball("synthetic")


@pytest.mark.parametrize("ball", [TRADITIONAL, SYNTHETIC], ids=["traditional", "synthetic"])
@pytest.mark.parametrize("speed", [27.0, 49.0])
@pytest.mark.parametrize("mass", [None, 1.0], ids=["wall", "free-mass"])
def test_energy_ledger_closes(ball, speed: float, mass: float | None) -> None:  # noqa: ANN001
    # Every joule in is either kinetic or strain energy at the end, or was dissipated by
    # the arms, bulk viscosity or hourglass forces; each of those is integrated on its own,
    # so the residual measures the time integration (found below 0.1 %). Required: 1 %.
    energy = wall_impact(ball, speed, mass_kg=mass).energy
    e_in = energy["kinetic_in"]
    assert e_in == pytest.approx(0.5 * ball.mass_kg * speed**2)
    assert abs(energy["residual"]) < 0.01 * e_in
    for loss in ("viscoelastic", "bulk_viscosity", "hourglass"):
        assert energy[loss] >= 0.0
    # Hourglass and bulk viscosity are numerical: they must stay small (LS-DYNA's rule of thumb
    # is hourglass < 10 % of internal energy; internal energy peaks near e_in here).
    assert energy["hourglass"] < 0.02 * e_in
    assert energy["bulk_viscosity"] < 0.05 * e_in
    assert energy["contact"] == 0.0  # separated
    if mass is None:
        assert energy["target_rigid"] == 0.0 and energy["target_vibration"] == 0.0


def test_traditional_ball_at_60_mph_in_the_expected_bands() -> None:
    # docs/physics.md §13 brackets a traditional ball on a rigid flat at 25-27 m/s at 10-17 kN and
    # 0.8-1.2 ms (Hertz at G0 and Ginf: 16.7 kN / 0.86 ms and 11.3 kN / 1.26 ms). A baseball's
    # COR at this speed is ~0.55 (MLB: 0.514-0.578 at 25.9 m/s on ash, which gives a little);
    # Table 3's constants were fitted to such tests, so 0.50-0.65 on a rigid wall.
    run = wall_impact(TRADITIONAL, 26.8)
    assert 10e3 < run.peak_force_N < 17e3
    assert 0.8e-3 < run.contact_time_s < 1.2e-3
    assert 0.50 < run.cor < 0.65
    assert run.rebound_m_s == pytest.approx(run.cor * 26.8)


def test_cor_falls_and_force_rises_with_speed() -> None:
    # The viscoelastic ball's COR is speed dependent (the paper's premise): faster impacts
    # strain it faster, into the lossy range of the arm (beta Tc ~ 10), and hit harder.
    slow, fast = wall_impact(TRADITIONAL, 26.8), wall_impact(TRADITIONAL, 49.0)
    assert fast.cor < slow.cor - 0.01
    assert fast.peak_force_N > 1.5 * slow.peak_force_N
    assert fast.contact_time_s < slow.contact_time_s


def test_synthetic_ball_at_49_m_s_is_softer() -> None:
    # Fig 2's set-up. The paper: synthetic balls' "lower stiffness ... leads to lower loads";
    # with G0 15x lower the peak must be well under the traditional ball's and the contact
    # longer (Hertz would say 0.34x and 2.2x).
    synth, trad = wall_impact(SYNTHETIC, 49.0), wall_impact(TRADITIONAL, 49.0)
    assert synth.peak_force_N < 0.7 * trad.peak_force_N
    assert synth.contact_time_s > 1.5 * trad.contact_time_s
    assert 0.0 < synth.cor < 1.0
    assert synth.pulse_width_s <= synth.contact_time_s


def test_free_mass_cor_uses_relative_speeds() -> None:
    # Equal masses: the struck mass leaves faster than the ball, both toward -z.
    run = wall_impact(TRADITIONAL, 27.0, mass_kg=TRADITIONAL.mass_kg)
    assert run.mass_velocity_m_s < run.rebound_m_s < 0.0
    assert run.cor == pytest.approx((run.rebound_m_s - run.mass_velocity_m_s) / 27.0)
    # Momentum: m (-v) = m v_ball + M v_mass.
    assert run.rebound_m_s + run.mass_velocity_m_s == pytest.approx(-27.0, rel=1e-12)


@pytest.mark.parametrize("speed", [-1.0, 0.0, math.nan, math.inf, True, "27"])
def test_bad_speed(speed) -> None:  # noqa: ANN001
    with pytest.raises(ModelError, match="impact speed") as info:
        wall_impact(TRADITIONAL, speed)
    assert "\n" not in str(info.value) and "> 0" in str(info.value)


@pytest.mark.parametrize("mass", [0.0, -2.0, math.nan])
def test_bad_mass(mass: float) -> None:
    with pytest.raises(ModelError, match="wall mass .* kg is not allowed"):
        wall_impact(TRADITIONAL, 27.0, mass_kg=mass)


def test_bad_mesh_name() -> None:
    with pytest.raises(ModelError, match="unknown ball mesh level 'medium'"):
        wall_impact(TRADITIONAL, 27.0, mesh="medium")
