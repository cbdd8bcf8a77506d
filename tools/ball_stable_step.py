"""The ball mesh's true stable step against the step the solver takes, and what a larger one costs.

    python tools/ball_stable_step.py            # coarse, default and fine meshes

Per mesh: the element estimate (ballfe_setup.stable_step), the true critical step of
central differences at rest (ballfe_setup.critical_step, 2 / omega_max of the lumped
M^-1 K) and the fraction of it the default step (tssfac 0.85 of the estimate) is. Then the
discretisation error of the step against the mesh's: bat impacts (traditional ball,
22 m/s swing, 27 m/s pitch) at tssfac 0.6, 0.85, 0.95 and 1.0 on the default mesh, and
the default mesh against the fine one at 0.85. Each tssfac twice: as FEOptions sizes the
contact springs (k = penalty_scale m / dt0^2, so a larger step makes them softer), and with
penalty_scale scaled by (tssfac / 0.85)^2 so that k stays the default's: the second is the
time integration's own error, the first adds the contact's change of stiffness.
"""

from __future__ import annotations

from solver import ballfe_setup as setup
from solver.ball import load_ball
from solver.ballfe import FEOptions
from solver.bat import load_bat
from solver.batimpact import bat_impact

TSSFACS = (0.6, 0.85, 0.95, 1.0)
IMPACTS = (("ash", 0.70), ("ash", 0.55), ("aluminum", 0.70))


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
    """Print hit speed and COR at each tssfac against the default-vs-fine mesh change."""
    ball = load_ball("traditional")
    for name, loc in IMPACTS:
        bat = load_bat(name)
        base = bat_impact(bat, ball, loc, 22.0, 27.0)
        fine = bat_impact(bat, ball, loc, 22.0, 27.0, mesh="fine")
        print(f"{name} at {loc * 1e3:.0f} mm: default mesh vs fine, hit speed "
              f"{base.hit_speed_m_s / fine.hit_speed_m_s - 1:+.2e}, COR {base.cor - fine.cor:+.5f}")
        default = FEOptions()
        for tss in TSSFACS:
            r = bat_impact(bat, ball, loc, 22.0, 27.0, options=FEOptions(tssfac=tss))
            same_k = FEOptions(tssfac=tss,
                               penalty_scale=default.penalty_scale * (tss / default.tssfac)**2)
            k = bat_impact(bat, ball, loc, 22.0, 27.0, options=same_k)
            print(f"   tssfac {tss:4.2f}: {r.steps:5d} steps, hit speed {r.hit_speed_m_s:.5f} m/s"
                  f" ({r.hit_speed_m_s / base.hit_speed_m_s - 1:+.2e} against 0.85), COR "
                  f"{r.cor:.5f}; the default's contact stiffness: "
                  f"{k.hit_speed_m_s / base.hit_speed_m_s - 1:+.2e}")


if __name__ == "__main__":
    steps_of_the_meshes()
    step_against_mesh_error()
