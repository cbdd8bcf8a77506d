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
