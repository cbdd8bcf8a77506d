"""The ball FE's time step: a discretisation, held to a converged run and kept stable.

The default step is 1.2 element estimates (ballfe.FEOptions.tssfac); until issue 14 it was
0.85. A step change is not a reordering of the same arithmetic: it moves every result by the
time integration's own error, which these tests bound against a run at a quarter of the
step. tests/test_solver_speed_regression.py guards the arithmetic, at the old step.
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
# A quarter of the default step: its own error is ~16x smaller (second order) than the
# default's, so the difference is the default step's error to within ~6 %.
CONVERGED = FEOptions(tssfac=0.3)
# An order of magnitude below the ball mesh's own discretisation error, which is 1.3e-3 to
# 1.8e-3 of the hit speed (default against fine mesh, tools/ball_stable_step.py): a step
# error this small changes nothing the model can tell apart. The default step measured
# up to 2.4e-5 (the old 0.85 up to 1.3e-5); at 1.5 estimates, beyond TSSFAC_MAX, 1.1e-4.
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
    assert run.steps < ref.steps / 3.5  # the steps really differ by the ratio 1.2 / 0.3
    assert run.hit_speed_m_s == pytest.approx(ref.hit_speed_m_s, rel=STEP_RTOL)
    assert run.omega_after_rad_s == pytest.approx(ref.omega_after_rad_s, rel=STEP_RTOL)


def test_the_energy_balance_holds_at_the_default_step() -> None:
    """The ledger's residual at the default step is as small as at a quarter of it."""
    # An explicit scheme near its stability limit gains energy: the residual would grow
    # with the step. The converged run's residual is 0.03 J of 206 J in (the ledger's
    # own bookkeeping: trapezoidal work integrals); 0.1 % of the energy in bounds both.
    b = load_bat("ash")
    for options in (FEOptions(), CONVERGED):
        e = bat_impact(b, BALL, 0.70, 22.0, 27.0, options=options).energy
        assert abs(e["residual_J"]) < 1e-3 * e["kinetic_in_J"], (options.tssfac, e)


def test_the_contact_springs_do_not_depend_on_the_step() -> None:
    """kpen is sized on penalty_tssfac alone: the same at any tssfac."""
    a = ballfe._prepared(BALL, "coarse", FEOptions(tssfac=0.6), 0.0)
    b = ballfe._prepared(BALL, "coarse", FEOptions(tssfac=1.2), 0.0)
    assert b.dt0 == pytest.approx(2.0 * a.dt0, rel=1e-15)
    assert (a.kpen == b.kpen).all()


def test_the_largest_step_is_allowed_with_softer_springs() -> None:
    """TSSFAC_MAX runs with springs sized on a larger step: the bounds leave it usable."""
    options = FEOptions(tssfac=ballfe.TSSFAC_MAX, penalty_tssfac=1.3, penalty_scale=0.4)
    run = bat_impact(load_bat("ash"), BALL, 0.70, 22.0, 27.0, options=options)
    ref = bat_impact(load_bat("ash"), BALL, 0.70, 22.0, 27.0,
                     options=FEOptions(tssfac=0.3, penalty_tssfac=1.3, penalty_scale=0.4))
    # the same contact: within the step's error bound of the converged run
    assert run.hit_speed_m_s == pytest.approx(ref.hit_speed_m_s, rel=STEP_RTOL)


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"tssfac": 1.5}, "tssfac = 1.5 must be in (0, 1.4]"),
        ({"tssfac": 0.0}, "tssfac = 0.0 must be in (0, 1.4]"),
        ({"penalty_tssfac": 2.0}, "penalty_tssfac = 2.0 must be in (0, 1.4]"),
        # springs of 1 m / (0.85 L/c)^2 are stable alone to 1.7 estimates; at 1.3 the
        # elements leave room for springs stable to 2.6 at least
        ({"tssfac": 1.3, "penalty_scale": 1.0}, "stable to at least 2.6"),
        # the default springs (2.4) leave TSSFAC_MAX out: it needs springs stable to 3.9
        ({"tssfac": 1.4}, "stable to at least 3.9"),
    ],
)
def test_steps_outside_the_stable_range_are_refused(kwargs: dict, words: str) -> None:
    """A step or spring beyond the bounds is a ModelError naming the value and the range."""
    with pytest.raises(ModelError, match=re.escape(words)):
        FEOptions(**kwargs)
