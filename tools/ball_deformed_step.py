"""The ball's true stable step mid-impact, against the element estimate the time loop follows.

    python tools/ball_deformed_step.py              # both balls, 30-74 m/s on the rigid wall

At rest the elements' estimate L / c is 1.5-1.7 times below the mesh's true critical step
(tools/ball_stable_step.py). Under compression the tangent stiffens faster than the
estimate shrinks. Per ball and wall speed, at half, once and 1.5 times the time of peak
force, this prints:
- the element estimate on the deformed mesh (ballfe.deformed_steps: ballfe_setup.stable_step
  on ballfe.state_at);
- the true critical step there (ballfe_setup.critical_step: the glassy tangent of that
  state, the contact springs left out);
- their ratio, the figure ballfe.CRITICAL_OVER_ESTIMATE budgets for;
- the fraction of critical that the step allowed there (tssfac estimates) is.

Then the largest tssfac the stability budget of FEOptions would allow at the worst ratio
measured, with the contact springs as they are.
"""

from __future__ import annotations

import math

import numpy as np

from solver import ballfe
from solver.ball import load_ball
from solver.errors import SolverError
from solver.target import rigid_wall

SPEEDS_M_S = (30.0, 45.0, 60.0, 70.0, 74.0)
FRACTIONS_OF_PEAK = (0.5, 1.0, 1.5)


def largest_tssfac(ratio: float, opts: ballfe.FEOptions) -> float:
    """The tssfac at which FEOptions' budget, with the elements at `ratio` (true critical
    over estimate) and the springs of opts, reaches 1 (the stability limit itself)."""
    return 1.0 / math.sqrt(1.0 / ratio**2 + 1.0 / opts.spring_step()**2)


def main() -> None:
    """Print the deformed meshes' ratios and the step they allow."""
    worst, opts = math.inf, ballfe.FEOptions()
    for name in ("traditional", "synthetic"):
        for speed in SPEEDS_M_S:
            try:
                res = ballfe.impact(load_ball(name), speed, rigid_wall())
            except SolverError as e:
                print(f"{name:11s} {speed:4.0f} m/s: fails at the default step ({e})")
                continue
            t_peak = float(res.t_s[np.argmax(res.force_N)])
            for frac in FRACTIONS_OF_PEAK:
                true, est = ballfe.deformed_steps(load_ball(name), speed, rigid_wall(),
                                                   frac * t_peak)
                dt = opts.tssfac * est
                worst = min(worst, true / est)
                print(f"{name:11s} {speed:4.0f} m/s at {frac:3.1f} t_peak "
                      f"({frac * t_peak * 1e6:6.1f} us): estimate {est * 1e9:6.1f} ns, true "
                      f"critical {true * 1e9:6.1f} ns ({true / est:.3f} x), the step allowed "
                      f"{dt * 1e9:6.1f} ns = {dt / true:.3f} of critical", flush=True)
    print(f"worst ratio {worst:.3f} (budgeted: CRITICAL_OVER_ESTIMATE "
          f"{ballfe.CRITICAL_OVER_ESTIMATE}); the budget of FEOptions reaches 1 at tssfac "
          f"{largest_tssfac(worst, opts):.3f} with the springs as they are (default "
          f"{opts.tssfac}, TSSFAC_MAX {ballfe.TSSFAC_MAX})")


if __name__ == "__main__":
    main()
