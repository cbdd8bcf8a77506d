"""Fig 2: the synthetic ball fired at the rigid load cell at 49 m/s (110 mph): force vs time.

The paper fitted the ball's G0 and beta to this curve (Table 3); its text gives no peak
force or duration, so the study reports batrig's and leaves the comparison to the figure.
"""

from __future__ import annotations

import functools

import numpy as np

from solver.ball import load_ball

from . import plots
from .common import StudyContext
from .output import Check, StudyOutput
from .points import WallPoint
from .settings import FIG2_SPEED_M_S

NAME = "fig2"
TITLE = "Fig 2: synthetic ball on the rigid load cell at 49 m/s, force vs time"
TAKES = frozenset({"--mesh"})


def run(ctx: StudyContext) -> StudyOutput:
    """One ball-on-load-cell impact."""
    s = ctx.settings
    ball = load_ball("synthetic")
    (o,) = ctx.runner.run([WallPoint(ball, FIG2_SPEED_M_S, s.mesh)], ctx.progress)
    start = o.t_s[int(np.argmax(o.force_N > 0))]
    rows = [{"time_ms": (t - start) * 1e3, "force_N": f}
            for t, f in zip(o.t_s.tolist(), o.force_N.tolist(), strict=True)]
    derived = {k: o[k] for k in ("peak_force_N", "contact_time_ms", "pulse_width_ms", "cor",
                                 "rebound_mps")}
    derived["impulse_Ns"] = float(np.trapezoid(o.force_N, o.t_s))
    checks = [Check(
        "force-time curve on the load cell (the curve Table 3's G0, beta were fitted to)",
        "a curve (Fig 2); the text gives no peak or duration",
        f"peak {o['peak_force_N'] / 1e3:.2f} kN, contact {o['contact_time_ms']:.2f} ms, "
        f"COR {o['cor']:.3f}", "—", None)]
    return StudyOutput(
        name=NAME, title=TITLE,
        conditions={"ball": ball.name, "speed_mps": FIG2_SPEED_M_S, "mesh": s.mesh},
        rows=rows, derived=derived, checks=checks,
        notes=["Compare with the paper's Fig 2 by eye: the digitised experiment is not in the "
               "text. `batrig fit-ball` fits G0 and beta to a measured curve."],
        figure=functools.partial(_figure, o.t_s - start, o.force_N),
    )


def _figure(t: np.ndarray, f: np.ndarray):
    fig, (ax,) = plots.new_figure(1, height=4.0)
    ax.plot(t * 1e3, f / 1e3, color=plots.colour("synthetic"), label="batrig FE")
    ax.set_xlabel("time from first contact (ms)")
    ax.set_ylabel("force on the load cell (kN)")
    ax.set_title(f"Synthetic ball at {FIG2_SPEED_M_S:g} m/s "
                 f"({FIG2_SPEED_M_S * plots.MPS_TO_MPH:.0f} mph)")
    ax.legend()
    return fig
