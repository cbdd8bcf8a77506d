"""Fig 9: contact force vs time on the aluminum bat for several barrel walls.

The paper: the maximum impulsive force rises with wall thickness; the impulse (the area,
which sets the hit speed) depends on the basis of comparison (Fig 10). The bats swing at
Fig 10's constant speed, omega = 49 rad/s; the walls scale as wallscale.py says.
"""

from __future__ import annotations

import functools

import numpy as np

from solver.ball import load_ball
from solver.bat import load_bat
from solver.inertia import mass_properties

from . import plots
from .common import StudyContext
from .output import Check, StudyOutput
from .points import ImpactPoint
from .settings import FIG10_OMEGA_RAD_S
from .swingbasis import swing_speed
from .wallscale import wall_family

NAME = "fig9"
TITLE = "Fig 9: contact force vs time, aluminum bat, several barrel walls"
TAKES = frozenset({"--pitch-speed", "--location", "--walls", "--mesh"})


def run(ctx: StudyContext) -> StudyOutput:
    """One impact per wall at the constant swing speed; peak force and impulse per wall."""
    s = ctx.settings
    ball = load_ball("traditional")
    bats = wall_family(load_bat("aluminum"), s.walls_mm)
    points = [ImpactPoint(b, ball, s.location_mm * 1e-3, swing_speed(b, FIG10_OMEGA_RAD_S),
                          s.pitch_speed_m_s, s.mesh) for b in bats.values()]
    outcomes = ctx.runner.run(points, ctx.progress)
    rows, per_wall = [], {}
    for (t, bat), o in zip(bats.items(), outcomes, strict=True):
        start = o.t_s[int(np.argmax(o.force_N > 0))]
        rows += [{"wall_mm": t, "time_ms": (ti - start) * 1e3, "force_N": fi}
                 for ti, fi in zip(o.t_s.tolist(), o.force_N.tolist(), strict=True)]
        mp = mass_properties(bat)
        per_wall[f"{t:g}"] = {
            "wall_mm": t, "mass_g": mp.mass_kg * 1e3, "moi_pivot_kgm2": mp.moi_pivot_kgm2,
            "peak_force_N": o["peak_force_N"], "contact_time_ms": o["contact_time_ms"],
            "impulse_Ns": float(np.trapezoid(o.force_N, o.t_s)),
            "hit_speed_mps": o["hit_speed_mps"], "hoop_freq_hz": o["hoop_freq_hz"],
        }
    peaks = [w["peak_force_N"] for w in per_wall.values()]
    rising = bool(np.all(np.diff(peaks) > 0)) if len(peaks) > 1 else None
    walls = list(per_wall.values())
    checks = [Check(
        "the maximum force rises with the wall (at every step of the walls)", "rises",
        " → ".join(f"{w['peak_force_N'] / 1e3:.1f}" for w in walls) + " kN over "
        + ", ".join(f"{w['wall_mm']:g}" for w in walls) + " mm",
        "—" if len(walls) < 2 else
        f"{100 * (walls[-1]['peak_force_N'] / walls[0]['peak_force_N'] - 1):+.0f} % over the range",
        rising)]
    return StudyOutput(
        name=NAME, title=TITLE,
        conditions={"bat": "aluminum (wall table scaled by t / 3 mm)", "ball": ball.name,
                    "location_mm": s.location_mm, "omega_rad_s": FIG10_OMEGA_RAD_S,
                    "pitch_speed_mps": s.pitch_speed_m_s, "walls_mm": list(s.walls_mm),
                    "mesh": s.mesh},
        rows=rows, derived={"walls": per_wall}, checks=checks,
        notes=[_impulse_note(walls)],
        figure=functools.partial(_figure, bats, outcomes),
    )


def _impulse_note(walls: list[dict]) -> str:
    """The paper's point that the area, not the peak, sets the hit speed, with the numbers."""
    text = ("The impulse (area under the curve), which sets the hit speed, is "
            + ", ".join(f"{w['impulse_Ns']:.2f}" for w in walls) + " N s over the same walls "
            "at this constant swing speed")
    return text + "; at constant power the basis changes it (fig10)."


def _figure(bats: dict, outcomes: list):
    fig, (ax,) = plots.new_figure(1, height=4.4)
    cmap = plots.wall_colours(len(bats))
    for (t, _), o, col in zip(bats.items(), outcomes, cmap, strict=True):
        start = o.t_s[int(np.argmax(o.force_N > 0))]
        ax.plot((o.t_s - start) * 1e3, o.force_N / 1e3, color=col, label=f"t = {t:g} mm")
    ax.set_xlabel("time from first contact (ms)")
    ax.set_ylabel("contact force (kN)")
    ax.set_title(f"Aluminum bat at omega = {FIG10_OMEGA_RAD_S:g} rad/s")
    ax.legend()
    return fig
