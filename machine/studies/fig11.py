"""Fig 11: the effective COR of Eq 7 vs impact location, wood and aluminum bats.

The paper: the COR varies by over a factor of three over the locations considered, against
the constant COR usually assumed; off the sweet spot the bat's vibration takes the energy.
"""

from __future__ import annotations

import functools

import numpy as np

from solver.ball import load_ball
from solver.bat import load_bat

from . import plots
from .common import StudyContext, curve_rows, impact_maker, user_bats
from .output import Check, StudyOutput
from .sweeps import Curve, location_curves

NAME = "fig11"
TITLE = "Fig 11: effective COR (Eq 7) vs impact location, ash and aluminum bats"
TAKES = frozenset({"--pitch-speed", "--swing-speed", "--locations", "--mesh", "--bat"})
BATS = ("ash", "aluminum")
PAPER_RATIO = 3.0


def _variation(cor: np.ndarray) -> tuple[str, float | None, bool]:
    """(text, max/min ratio or None if the COR reaches 0 or below, over 3x?)."""
    lo, hi = float(cor.min()), float(cor.max())
    if lo <= 0:
        return f"{lo:.3f} to {hi:.3f} (changes sign: no finite ratio)", None, True
    return f"{lo:.3f} to {hi:.3f}: x{hi / lo:.2f}", hi / lo, hi / lo > PAPER_RATIO


def _summary(x: np.ndarray, cor: np.ndarray, ratio: float | None) -> dict:
    return {"cor_min": float(cor.min()), "cor_max": float(cor.max()), "ratio": ratio,
            "cor_max_at_mm": float(x[int(np.argmax(cor))])}


def run(ctx: StudyContext) -> StudyOutput:
    """Sweep both bats; the ratio of the largest to the smallest COR on the grid."""
    s = ctx.settings
    ball = load_ball("traditional")
    makers = {n: impact_maker(load_bat(n), ball, s.swing_speed_m_s, s.pitch_speed_m_s, s.mesh)
              for n in BATS}
    yours = user_bats(s, makers)
    makers.update({label: impact_maker(b, ball, s.swing_speed_m_s, s.pitch_speed_m_s, s.mesh)
                   for label, b in yours.items()})
    curves = location_curves(ctx.runner, makers, s.locations_mm, "cor", "max", ctx.progress,
                             refine=False)
    bat_names = {**{n: n for n in BATS}, **{label: b.name for label, b in yours.items()}}
    ids = {n: {"bat": bat_names[n], "ball": ball.name, "swing_speed_mps": s.swing_speed_m_s,
               "pitch_speed_mps": s.pitch_speed_m_s} for n in curves}
    checks, derived = [], {}
    for n in BATS:
        x, cor = curves[n].grid("cor")
        text, ratio, ok = _variation(cor)
        checks.append(Check(f"COR varies by over a factor of three over the grid: {n}",
                            f"over x{PAPER_RATIO:g}", text, "—", ok))
        derived[n] = _summary(x, cor, ratio)
    for label in yours:
        x, cor = curves[label].grid("cor")
        derived.setdefault("your_bats", {})[label] = _summary(x, cor, _variation(cor)[1])
    return StudyOutput(
        name=NAME, title=TITLE,
        conditions={"ball": ball.name, "swing_speed_mps": s.swing_speed_m_s,
                    "pitch_speed_mps": s.pitch_speed_m_s, "locations_mm": list(s.locations_mm),
                    "mesh": s.mesh},
        rows=curve_rows(curves, ids), derived=derived, checks=checks,
        notes=["COR = (v_h - omega2 r) / (v_p + omega1 r) with omega2 the bat's rigid rotation "
               "after the impact (Eq 7 in docs/design.md's signs); the ratio depends on the grid: "
               "inside 450 mm the COR approaches 0 and the ratio grows without bound."],
        figure=functools.partial(_figure, curves, list(yours)),
    )


def _figure(curves: dict[str, Curve], yours: list[str]):
    fig, (ax,) = plots.new_figure(1, height=4.2)
    for n, c in curves.items():
        x, cor = c.grid("cor")
        col = plots.user_colour(yours.index(n)) if n in yours else plots.colour(n)
        ax.plot(x, cor, "o-", ms=3, color=col, label=n)
    ax.set_ylabel("effective COR, Eq 7")
    plots.location_axis(ax)
    ax.set_title("Traditional ball")
    ax.legend()
    return fig
