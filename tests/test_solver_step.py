"""The ball FE's time step: a discretisation, held to a converged run and kept stable.

The step is FEOptions.tssfac (0.85) element estimates; the contact springs are sized on a
step of their own (penalty_tssfac), so the step's own error can be measured against a run
at a smaller one with the same contact. tests/test_solver_speed_regression.py guards the
arithmetic; these tests bound the discretisation and the options that would be unstable.
"""

from __future__ import annotations

import re

import pytest

from solver import ballfe
from solver.ball import load_ball
from solver.ballfe import FEOptions
from solver.bat import load_bat
from solver.batimpact import bat_impact
from solver.errors import ModelError

BALL = load_ball("traditional")
# Under a third of the default step: its own error is ~9x smaller (second order) than the
# default's, so the difference is the default step's error to within ~12 %.
CONVERGED = FEOptions(tssfac=0.3)
# An order of magnitude below the ball mesh's own discretisation error, which is 1.3e-3 to
# 1.8e-3 of the hit speed (default against fine mesh, tools/ball_stable_step.py): a step
# error this small changes nothing the model can tell apart. The default step measured up
# to 1.2e-5 (aluminum at 450 mm, 40/40 m/s).
STEP_RTOL = 1e-4

CASES = [  # bat, location (m), swing and pitch (m/s): the demo's, a hard hit, an off-sweet one
    ("ash", 0.70, 22.0, 27.0),
    ("aluminum", 0.45, 40.0, 40.0),
    ("ash", 0.55, 22.0, 27.0),
]


@pytest.mark.parametrize(("bat", "loc", "swing", "pitch"), CASES)
def test_default_step_is_within_its_error_bound_of_a_converged_run(
    bat: str, loc: float, swing: float, pitch: float
) -> None:
    """Hit speed and omega at the default step within STEP_RTOL of a run at 0.3."""
    b = load_bat(bat)
    run = bat_impact(b, BALL, loc, swing, pitch)
    ref = bat_impact(b, BALL, loc, swing, pitch, options=CONVERGED)
    assert run.steps < ref.steps / 2.5  # the steps really differ by the ratio 0.85 / 0.3
    assert run.hit_speed_m_s == pytest.approx(ref.hit_speed_m_s, rel=STEP_RTOL)
    assert run.omega_after_rad_s == pytest.approx(ref.omega_after_rad_s, rel=STEP_RTOL)


def test_the_soft_ball_s_hard_hit_runs_at_the_default_step() -> None:
    """The synthetic ball at 30/40 m/s, where 1.2 estimates inverted an element, runs."""
    # Its compressed mesh's true critical step falls to 1.12 estimates (see ballfe's
    # CRITICAL_OVER_ESTIMATE): at 1.2 this impact failed (an element inverted), at 0.3 to
    # 1.1 it ran. Unstable steps gain energy: the residual stays under 0.1 % of it.
    run = bat_impact(load_bat("ash"), load_ball("synthetic"), 0.70, 30.0, 40.0)
    assert abs(run.energy["residual_J"]) < 1e-3 * run.energy["kinetic_in_J"]


def test_the_energy_balance_holds_at_the_default_step() -> None:
    """The ledger's residual at the default step is as small as at 0.3."""
    # An explicit scheme near its stability limit gains energy: the residual would grow
    # with the step. The converged run's residual is 0.03 J of 206 J in (the ledger's
    # own bookkeeping: trapezoidal work integrals); 0.1 % of the energy in bounds both.
    b = load_bat("ash")
    for options in (FEOptions(), CONVERGED):
        e = bat_impact(b, BALL, 0.70, 22.0, 27.0, options=options).energy
        assert abs(e["residual_J"]) < 1e-3 * e["kinetic_in_J"], (options.tssfac, e)


def test_the_contact_springs_do_not_depend_on_the_step() -> None:
    """kpen is sized on penalty_tssfac alone: the same at any tssfac."""
    a = ballfe._prepared(BALL, "coarse", FEOptions(tssfac=0.4), 0.0)
    b = ballfe._prepared(BALL, "coarse", FEOptions(tssfac=0.8), 0.0)
    assert b.dt0 == pytest.approx(2.0 * a.dt0, rel=1e-15)
    assert (a.kpen == b.kpen).all()


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"tssfac": 1.2}, "tssfac = 1.2 must be in (0, 1]"),
        ({"tssfac": 0.0}, "tssfac = 0.0 must be in (0, 1]"),
        ({"penalty_tssfac": 2.0}, "penalty_tssfac = 2.0 must be in (0, 1]"),
        # springs of 1 m / (0.85 L/c)^2 are stable alone to 1.7 estimates; at 1.0 the
        # elements' (1 / 1.1)^2 leaves room for springs stable to 2.4 at least
        ({"tssfac": 1.0, "penalty_scale": 1.0}, "stable to at least 2.4"),
        # springs sized on a tenth of the estimate: stable alone to 0.28 of it, where the
        # default step needs 1.34
        ({"penalty_tssfac": 0.1}, "stable to at least 1.34"),
    ],
)
def test_steps_outside_the_stable_range_are_refused(kwargs: dict, words: str) -> None:
    """A step or spring beyond the bounds is a ModelError naming the value and the range."""
    with pytest.raises(ModelError, match=re.escape(words)):
        FEOptions(**kwargs)


def test_the_largest_step_runs_with_the_default_springs() -> None:
    """TSSFAC_MAX (1.0, the bound before the springs had a step of their own) is allowed
    with the default springs and stays within STEP_RTOL of the converged run."""
    b = load_bat("ash")
    run = bat_impact(b, BALL, 0.70, 22.0, 27.0, mesh="coarse",
                     options=FEOptions(tssfac=ballfe.TSSFAC_MAX))
    ref = bat_impact(b, BALL, 0.70, 22.0, 27.0, mesh="coarse", options=CONVERGED)
    assert run.hit_speed_m_s == pytest.approx(ref.hit_speed_m_s, rel=STEP_RTOL)


@pytest.mark.parametrize(("ball", "speed", "fraction", "measured"), [
    ("traditional", 74.0, 1.5, 1.304),  # the traditional ball's lowest (30-74 m/s)
    ("synthetic", 70.0, 1.0, 1.122),  # the lowest of both (tools/ball_deformed_step.py)
])
def test_the_deformed_mesh_keeps_the_ratio_the_step_budget_assumes(
    ball: str, speed: float, fraction: float, measured: float
) -> None:
    """Mid-impact, the true critical step over the element estimate stays at or above
    CRITICAL_OVER_ESTIMATE, the ratio FEOptions' stability budget is built on."""
    # The ratio is 1.5-1.7 at rest and falls as the compressed mesh stiffens; the hardest
    # wall impacts that run (the synthetic ball inverts an element at 74 m/s) give the two
    # lowest. Should the element or the estimate change so that it falls below the budget,
    # the default step would no longer be known to be stable: this test says so.
    from solver.target import rigid_wall

    b = load_ball(ball)
    run = ballfe.impact(b, speed, rigid_wall())
    t_peak = float(run.t_s[run.force_N.argmax()])
    true, estimate = ballfe.deformed_steps(b, speed, rigid_wall(), fraction * t_peak)
    assert true / estimate >= ballfe.CRITICAL_OVER_ESTIMATE
    # The measurement the constant's comment quotes, to its three decimals: both are
    # deterministic (eigsh to 1e-8), so a drift means the model moved
    assert true / estimate == pytest.approx(measured, abs=1e-3)


def test_the_state_before_contact_is_the_ball_at_rest() -> None:
    """deformed_steps before the ball touches gives the steps of the mesh at rest."""
    from solver import ballfe_setup as setup
    from solver.target import rigid_wall

    # 0.1 us into the flight the ball has only translated (its 0.07 mm gap takes 2.4 us at
    # 30 m/s): its steps are the resting mesh's, to round-off in the coordinates.
    true, estimate = ballfe.deformed_steps(BALL, 30.0, rigid_wall(), 1e-7)
    mesh, par, x, ref = setup.mesh_at_rest(BALL, "default", FEOptions())
    rest = setup.stable_step(x, mesh.elements, ref, par)
    assert estimate == pytest.approx(rest, rel=1e-9)
    assert true == pytest.approx(setup.critical_step(
        x, mesh.elements, ref, par, mesh.lumped_mass(BALL.mass_kg), mesh.axis), rel=1e-6)


def test_state_at_refuses_a_time_it_cannot_reach() -> None:
    """A time after the impact is over, or not a time, is one clear ModelError."""
    from solver.target import rigid_wall

    with pytest.raises(ModelError, match="the impact was over at"):
        ballfe.state_at(BALL, 30.0, rigid_wall(), 0.04)
    with pytest.raises(ModelError, match="must be a finite time > 0"):
        ballfe.state_at(BALL, 30.0, rigid_wall(), -1.0)


def test_the_deformed_steps_compile_no_second_element_kernel() -> None:
    """deformed_steps runs the element kernels on the array types impact() compiled them
    for: a read-only input would compile them again (tens of seconds on a fresh clone)."""
    from solver import ballfe_element as el
    from solver.target import rigid_wall

    ballfe.impact(BALL, 30.0, rigid_wall())
    kernels = (el.element_update, el.element_scatter)
    before = [len(k.signatures) for k in kernels]
    ballfe.deformed_steps(BALL, 30.0, rigid_wall(), 2e-4)
    assert [len(k.signatures) for k in kernels] == before
