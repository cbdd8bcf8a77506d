"""The ball mesh's true stable step against the step the solver takes, and what the step costs.

    python tools/ball_stable_step.py            # coarse, default and fine meshes

Per mesh: the element estimate (ballfe_setup.stable_step), the true critical step of
central differences at rest (ballfe_setup.critical_step, 2 / omega_max of the lumped
M^-1 K) and the fraction of it the default step (FEOptions.tssfac element estimates) is.
Then the discretisation error of the step against the mesh's: bat impacts (traditional
ball) at tssfac 0.3 (the converged reference), 0.6, 0.85 (the default) and 1.0
(ballfe.TSSFAC_MAX) on the default mesh, and the default mesh against the fine one. Each
tssfac twice: with the contact springs sized on FEOptions.penalty_tssfac (0.85, whatever
the step: the time integration's own error), and sized on the step itself (penalty_tssfac
= tssfac, k ~ 1 / dt^2, as before the two were decoupled: a larger step then also makes
the contact softer).
"""

from __future__ import annotations

from solver import ballfe_setup as setup
from solver.ball import load_ball
from solver.ballfe import FEOptions
from solver.bat import load_bat
from solver.batimpact import bat_impact

TSSFACS = (0.6, 0.85, 1.0)
CONVERGED = 0.3
IMPACTS = (("ash", 0.70, 22.0, 27.0), ("ash", 0.55, 22.0, 27.0), ("aluminum", 0.70, 22.0, 27.0),
           ("aluminum", 0.45, 40.0, 40.0))


def steps_of_the_meshes() -> None:
    """Print each mesh's element estimate, true critical step and the default's fraction."""
    ball, opts = load_ball("traditional"), FEOptions()
    for level in ("coarse", "default", "fine"):
        grid, par, x, ref = setup.mesh_at_rest(ball, level, opts)
        estimate = setup.stable_step(x, grid.elements, ref, par)
        true = setup.critical_step(x, grid.elements, ref, par,
                                   grid.lumped_mass(ball.mass_kg), grid.axis)
        used = opts.tssfac * estimate
        print(f"{level:8s} element estimate {estimate * 1e9:7.1f} ns, true critical step "
              f"{true * 1e9:7.1f} ns ({true / estimate:.3f} x), the step taken "
              f"{used * 1e9:7.1f} ns = {used / true:.3f} of critical")


def step_against_mesh_error() -> None:
    """Print hit speed and COR at each tssfac against a converged run and the mesh change."""
    ball = load_ball("traditional")
    for name, loc, swing, pitch in IMPACTS:
        bat = load_bat(name)
        ref = bat_impact(bat, ball, loc, swing, pitch, options=FEOptions(tssfac=CONVERGED))
        base = bat_impact(bat, ball, loc, swing, pitch)
        fine = bat_impact(bat, ball, loc, swing, pitch, mesh="fine")
        print(f"{name} at {loc * 1e3:.0f} mm, {swing:g}/{pitch:g} m/s: tssfac {CONVERGED} "
              f"{ref.steps} steps, hit speed {ref.hit_speed_m_s:.5f} m/s; default mesh vs fine "
              f"{base.hit_speed_m_s / fine.hit_speed_m_s - 1:+.2e}, COR {base.cor - fine.cor:+.5f}")
        for tss in TSSFACS:
            r = bat_impact(bat, ball, loc, swing, pitch, options=FEOptions(tssfac=tss))
            soft = bat_impact(bat, ball, loc, swing, pitch,
                              options=FEOptions(tssfac=tss, penalty_tssfac=tss))
            print(f"   tssfac {tss:4.2f}: {r.steps:5d} steps, against {CONVERGED}: hit speed "
                  f"{r.hit_speed_m_s / ref.hit_speed_m_s - 1:+.2e}, omega "
                  f"{r.omega_after_rad_s / ref.omega_after_rad_s - 1:+.2e}; springs sized on "
                  f"the step: hit speed {soft.hit_speed_m_s / ref.hit_speed_m_s - 1:+.2e}")


if __name__ == "__main__":
    steps_of_the_meshes()
    step_against_mesh_error()
