"""Fig 6: hit-ball speed vs location, ash and reinforced bats 15 % heavier, 22 and 13 m/s swings.

The paper: the hit speed varies parabolically with location and is highest at around
700 mm. Its bats were 15 % heavier than Table 1's: every density is scaled by 1.15, so mass
and MOI rise 15 % and the CG stays.
"""

from __future__ import annotations

import functools

import numpy as np

from solver.ball import load_ball
from solver.bat import load_bat
from solver.inertia import mass_properties

from . import plots
from .analysis import quadratic_r2
from .common import StudyContext, curve_rows, extremum_text, impact_maker, signed
from .output import Check, StudyOutput
from .settings import FIG6_DENSITY_SCALE, FIG6_SWING_SPEEDS_M_S
from .sweeps import Curve, location_curves

NAME = "fig6"
TITLE = "Fig 6: hit-ball speed vs location, ash and reinforced bats 15 % heavier, 22 and 13 m/s"
TAKES = frozenset({"--pitch-speed", "--locations", "--mesh"})
PAPER_SWEET_SPOT_MM = 700.0


def run(ctx: StudyContext) -> StudyOutput:
    """Sweep the four curves and compare their peaks and shapes with the paper's."""
    s = ctx.settings
    ball = load_ball("traditional")
    bats = {n: load_bat(n).with_density_scale(FIG6_DENSITY_SCALE) for n in ("ash", "reinforced")}
    makers, ids = {}, {}
    for n, bat in bats.items():
        for v in FIG6_SWING_SPEEDS_M_S:
            label = f"{n} x{FIG6_DENSITY_SCALE:g}, {v:g} m/s"
            makers[label] = impact_maker(bat, ball, v, s.pitch_speed_m_s, s.mesh)
            ids[label] = {"bat": bat.name, "ball": ball.name, "swing_speed_mps": v,
                          "pitch_speed_mps": s.pitch_speed_m_s}
    curves = location_curves(ctx.runner, makers, s.locations_mm, "hit_speed_mps", "max",
                             ctx.progress)
    checks, derived = [], {"sweet_spots": {}, "quadratic_r2": {}, "bats": {}}
    for label, c in curves.items():
        e = c.extremum
        diff = None if e is None or e.x_mm is None else e.x_mm - PAPER_SWEET_SPOT_MM
        checks.append(Check(f"highest hit speed at around 700 mm (within 25 mm): {label}",
                            "~700 mm", extremum_text(c), signed(diff, "mm", 0),
                            None if diff is None else abs(diff) <= 25.0))
        derived["sweet_spots"][label] = None if e is None else e.as_dict()
    for label, c in curves.items():
        x, v = c.grid("hit_speed_mps")
        r2 = quadratic_r2(x, v)
        derived["quadratic_r2"][label] = r2
        checks.append(Check(f"parabolic: one interior peak, rising to it and falling beyond it "
                            f"on every grid step: {label}", "parabolic",
                            f"{_shape(x, v)}; one parabola's R² = {r2:.3f}", "—",
                            _unimodal(v)))
    for bat in bats.values():
        mp = mass_properties(bat)
        derived["bats"][bat.name] = {"mass_g": mp.mass_kg * 1e3, "cg_mm": mp.cg_m * 1e3,
                                     "moi_pivot_kgm2": mp.moi_pivot_kgm2}
    return StudyOutput(
        name=NAME, title=TITLE,
        conditions={"ball": ball.name, "density_scale": FIG6_DENSITY_SCALE,
                    "swing_speeds_mps": list(FIG6_SWING_SPEEDS_M_S),
                    "pitch_speed_mps": s.pitch_speed_m_s, "locations_mm": list(s.locations_mm),
                    "mesh": s.mesh},
        rows=curve_rows(curves, ids), derived=derived, checks=checks,
        notes=["The paper's experiment points are not in its text; batrig's curves are the "
               "model's alone (the paper: predictions 'correlate well' with experiment). "
               "'Parabolic' is judged as one interior peak; a single parabola fits the whole "
               "grid only roughly (R² in the table): the model's curve is skewed, nearly "
               "straight inside 650 mm and falling faster beyond the peak."],
        figure=functools.partial(_figure, curves),
    )


def _unimodal(v: np.ndarray) -> bool | None:
    """True if v rises strictly to one interior maximum and falls strictly after it."""
    if len(v) < 3:
        return None
    i = int(np.argmax(v))
    return bool(0 < i < len(v) - 1 and np.all(np.diff(v[:i + 1]) > 0)
                and np.all(np.diff(v[i:]) < 0))


def _shape(x: np.ndarray, v: np.ndarray) -> str:
    i = int(np.argmax(v))
    return f"{v[0]:.1f} → {v[i]:.1f} (at {x[i]:g} mm) → {v[-1]:.1f} m/s"


def _figure(curves: dict[str, Curve]):
    fig, (ax,) = plots.new_figure(1, height=4.6)
    for label, c in curves.items():
        col = plots.colour(label)
        style = "o-" if label.endswith(f"{FIG6_SWING_SPEEDS_M_S[0]:g} m/s") else "s--"
        x, v = c.grid("hit_speed_mps")
        ax.plot(x, v, style, ms=3, color=col, label=label)
        e = c.extremum
        if e is not None and e.x_mm is not None:
            ax.plot([e.x_mm], [e.value], "v", ms=8, color=col)
    ax.axvline(PAPER_SWEET_SPOT_MM, color="grey", linestyle=":", label="paper: ~700 mm")
    ax.set_ylabel("hit-ball speed (m/s)")
    plots.mph_axis(ax)
    plots.location_axis(ax)
    ax.set_title("Bats 15 % heavier than Table 1 (triangles: sweet spots)")
    ax.legend(fontsize="small", loc="lower center")
    return fig
