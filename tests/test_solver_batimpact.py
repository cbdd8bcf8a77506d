"""The ball on the swinging bat: limits, conservation, and the paper's trends (Figs 6, 11, 12)."""

from __future__ import annotations

import numpy as np
import pytest

from solver import ballfe
from solver.ball import load_ball
from solver.bat import load_bat
from solver.batimpact import bat_impact
from solver.batmodal import swing_omega
from solver.errors import ModelError
from solver.target import free_mass

BALL = load_ball("traditional")
GRID_MM = np.arange(450, 801, 25)


@pytest.fixture(scope="module")
def ash_sweep():
    """The issue's sweep: ash, traditional ball, 22 m/s swing, 27 m/s pitch, 450:800:25 mm."""
    bat = load_bat("ash")
    return [bat_impact(bat, BALL, x / 1e3, 22.0, 27.0) for x in GRID_MM]


def closed_form_hit_speed(bat, loc: float, swing: float, pitch: float, mesh: str) -> float:
    """Eqs 6-7 for a rigid pivoted bat, with the ball's COR against its effective mass I/r^2."""
    from solver.inertia import mass_properties

    i_p = mass_properties(bat).moi_pivot_kgm2
    r = loc - bat.pivot_m
    m_eff = i_p / r**2
    u1 = swing_omega(bat, swing) * r
    rel = pitch + u1
    run = ballfe.impact(BALL, rel, free_mass(m_eff), mesh=mesh)
    # The struck mass recoils toward -z; the ball separates toward +z.
    e = (run.final_velocity_m_s - run.qd_final[0] / np.sqrt(m_eff)) / rel
    m = BALL.mass_kg
    return ((m - e * m_eff) * (-pitch) + (1 + e) * m_eff * u1) / (m + m_eff)


def test_rigid_bat_limit() -> None:
    # As the bat's moduli grow, its vibration takes no energy and the hit speed converges
    # to the rigid pivoted bat: Eqs 6-7 with the ball's COR against a free mass I/r^2 at
    # the same relative speed. 2 %: the bound; the beam still rotates its section
    # at the contact point, which the free mass does not.
    bat = load_bat("ash")
    speeds = [bat_impact(bat.with_stiffness_scale(s), BALL, 0.70, 22.0, 27.0).hit_speed_m_s
              for s in (100.0, 1000.0)]
    # Converged: a tenfold stiffer bat changes the hit speed by < 0.2 % (the FE's own noise).
    assert speeds[1] == pytest.approx(speeds[0], rel=2e-3)
    rigid = closed_form_hit_speed(bat, 0.70, 22.0, 27.0, "default")
    assert speeds[1] == pytest.approx(rigid, rel=0.02)


@pytest.mark.parametrize("loc", [0.60, 0.70])
def test_rigid_bat_pivot_impulse_is_the_percussion_formula(loc: float) -> None:
    # A rigid bat pinned at the pivot, struck by an impulse J at r from it: the pivot gives
    # J_p = J (1 - r / r_cop), r_cop = I_p / (m d_cg), zero at the centre of percussion
    # (+ inside it, - outside). Over the contact of a 1000x stiffer bat the model's pivot
    # reaction integrates to that within 0.01 J (the beam's section rotation and the
    # contact's first and last samples).
    from solver.inertia import mass_properties

    bat = load_bat("ash")
    r = bat_impact(bat.with_stiffness_scale(1000.0), BALL, loc, 22.0, 27.0)
    on = np.flatnonzero(r.force_N > 0)
    span = slice(int(on[0]), int(on[-1]) + 1)
    impulse = np.trapezoid(r.force_N[span], r.t_s[span])
    pivot = np.trapezoid(r.pivot_reaction_N[span], r.t_s[span])
    r_cop = mass_properties(bat).cop_m - bat.pivot_m
    assert pivot / impulse == pytest.approx(1.0 - (loc - bat.pivot_m) / r_cop, abs=0.01)


@pytest.mark.parametrize("name", ["ash", "aluminum"])
def test_ledger_closes(name: str) -> None:
    # Every joule of the kinetic energy in is accounted for, to 1 % (the bound).
    r = bat_impact(load_bat(name), BALL, 0.65, 22.0, 27.0)
    e = r.energy
    assert abs(e["residual_J"]) < 0.01 * e["kinetic_in_J"]
    assert e["bat_vibration_J"] > 0 and e["dissipated_viscoelastic_J"] > 0


def test_momentum_about_pivot_eq6() -> None:
    # Eq 6 (signed): I w1 - m v_p r = I w2 + m v_h r, to the FE's round-off.
    bat = load_bat("ash")
    r = bat_impact(bat, BALL, 0.60, 22.0, 27.0)
    from solver.batmodal import bat_modal

    i_p = bat_modal(bat, 0.60).moi_kgm2
    arm = 0.60 - bat.pivot_m
    before = i_p * r.omega_before_rad_s - BALL.mass_kg * 27.0 * arm
    after = i_p * r.omega_after_rad_s + BALL.mass_kg * r.hit_speed_m_s * arm
    # The vibration modes carry no angular momentum about the pivot (M-orthogonal to the
    # rigid rotation), so the rigid parts alone balance.
    assert after == pytest.approx(before, rel=1e-6)


def test_hit_speed_peaks_near_700(ash_sweep) -> None:
    # Fig 6: parabolic, highest at around 700 mm. The model's peak by a fitted parabola
    # through the three best points: 709 mm; the paper's "around 700" is read as +/-25 mm.
    v = np.array([r.hit_speed_m_s for r in ash_sweep])
    i = int(np.argmax(v))
    a, b, _ = np.polyfit(GRID_MM[i - 1:i + 2], v[i - 1:i + 2], 2)
    assert -b / (2 * a) == pytest.approx(700.0, abs=25.0)
    assert v[0] < v[i] and v[-1] < v[i]


def test_cor_varies_threefold(ash_sweep) -> None:
    # Fig 11: the effective COR varies by over a factor of three across the grid.
    cor = np.array([r.cor for r in ash_sweep])
    assert cor.max() / cor.min() > 3.0


def test_pivot_reaction_minimum(ash_sweep) -> None:
    # Fig 12: the paper's minimum of the maximum pivot reaction is at 690 mm (wood), near
    # the COP (673 mm here). The model's is NOT there: it is at 750-775 mm, where the second
    # and third pinned modes have nodes (717, 744 mm), because with a rigid pin the maximum
    # over the 2 ms window is set by the vibration the impact leaves, not by the rigid-body
    # reaction that vanishes at the COP. Asserted as the model's honest figure.
    reaction = np.array([r.pivot_reaction_max_N for r in ash_sweep])
    x_min = GRID_MM[int(np.argmin(reaction))]
    assert 725 <= x_min <= 800
    # Away from the sweet zone, toward the handle, the reaction is larger (as in Fig 12).
    assert reaction[GRID_MM == 550][0] > 1.5 * reaction.min()


def test_stationary_bat_is_allowed() -> None:
    # ASTM F2219's set-up: the bat at rest, the ball fired at it; the ball pushes the bat
    # backwards (w2 < 0, against the swing direction) and rebounds (0 < e_A < 0.5).
    r = bat_impact(load_bat("ash"), BALL, 0.70, 0.0, 40.0)
    assert r.omega_after_rad_s < 0 and 0 < r.e_a < 0.5
    assert r.cor == pytest.approx((r.hit_speed_m_s - r.omega_after_rad_s * 0.625) / 40.0)


@pytest.mark.parametrize(
    ("loc", "swing", "pitch", "fragment"),
    [
        (0.90, 22.0, 27.0, "off the hitting surface"),
        (0.10, 22.0, 27.0, "grips"),
        (0.70, -1.0, 27.0, "swing speed"),
        (0.70, 22.0, float("nan"), "pitch speed"),
        (0.70, 0.0, 0.0, "both 0"),
    ],
)
def test_bad_impacts(loc, swing, pitch, fragment) -> None:
    with pytest.raises(ModelError, match=fragment):
        bat_impact(load_bat("ash"), BALL, loc, swing, pitch)


def test_modal_truncation_converged() -> None:
    # 60 modes (to ~37 kHz) against 120: the hit speed changes by < 0.2 %.
    bat = load_bat("aluminum")
    a = bat_impact(bat, BALL, 0.75, 22.0, 27.0, n_modes=60).hit_speed_m_s
    b = bat_impact(bat, BALL, 0.75, 22.0, 27.0, n_modes=120).hit_speed_m_s
    assert a == pytest.approx(b, rel=2e-3)


def test_mesh_refinement_under_one_percent() -> None:
    # Default against fine ball mesh: hit speed within 1 % (the bound).
    bat = load_bat("ash")
    a = bat_impact(bat, BALL, 0.70, 22.0, 27.0, mesh="default").hit_speed_m_s
    b = bat_impact(bat, BALL, 0.70, 22.0, 27.0, mesh="fine").hit_speed_m_s
    assert a == pytest.approx(b, rel=0.01)


def test_time_step_refinement_under_one_percent() -> None:
    # Half the step (tssfac 1.2 -> 0.6 element estimates): the hit speed moves by < 1 %.
    bat = load_bat("ash")
    a = bat_impact(bat, BALL, 0.70, 22.0, 27.0).hit_speed_m_s
    b = bat_impact(bat, BALL, 0.70, 22.0, 27.0,
                   options=ballfe.FEOptions(tssfac=0.6)).hit_speed_m_s
    assert a == pytest.approx(b, rel=0.01)
