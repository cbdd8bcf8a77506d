"""Durability, the paper's motive: peak bending stress in the wood against ash's modulus of rupture.

The paper proposes the handle sleeve to make wood bats last (their failures sit at 250-500
mm) and shows in Fig 8 that it has a negligible effect on hit speed. This study puts a
number beside that: for ash and the three sleeved bats, the peak bending stress in the wood
itself (under a sleeve, the wood's outer fibre, not the sleeve's) anywhere along the bat
outside the grips, against impact location and swing speed, and its margin against the
modulus of rupture of white ash. The pivot is the rigid pin unless --grip-stiffness is
given; the cited rubber grips are swept at 22 m/s beside it (the pin overstates the
handle's bending near the grips).
"""

from __future__ import annotations

import functools

import numpy as np

from solver.ball import load_ball
from solver.bat import load_bat
from solver.grip import RUBBER_GRIPS

from . import plots
from .common import StudyContext, curve_rows, impact_maker, pct
from .output import Check, StudyOutput
from .settings import FIG6_SWING_SPEEDS_M_S
from .sweeps import Curve, location_curves

NAME = "durability"
TITLE = "Durability: peak bending stress in the wood vs impact location and swing speed"
TAKES = frozenset({"--pitch-speed", "--locations", "--mesh", "--grip-stiffness",
                   "--grip-damping"})
BATS = ("ash", "reinforced", "reinforced-braided", "reinforced-carbon")
# White ash, clear wood at 12 % moisture content: modulus of rupture 103 MPa (15,000
# lbf/in^2), USDA Forest Products Laboratory, Wood Handbook (FPL-GTR-190, 2010), Table 5-3a.
ASH_MOR_PA = 103e6
# The paper's swing speeds: Fig 6's 13 and 22 m/s, and Figs 9-10's 31 m/s at the 6-in
# point (their omega of 49 rad/s on the ash bat's 635 mm from pivot to 6-in point).
FIG10_SWING_M_S = 31.0
SWING_SPEEDS_M_S = (min(FIG6_SWING_SPEEDS_M_S), max(FIG6_SWING_SPEEDS_M_S), FIG10_SWING_M_S)
GRIPPED_SWING_M_S = 22.0
WOOD = "peak_core_bending_stress_Pa"
BARREL_HITS_MM = 600.0  # impacts from here out: the barrel, where the ball is meant to be hit
SLEEVE = "peak_bending_stress_Pa"


def _label(bat: str, speed: float, gripped: bool = False) -> str:
    return f"{bat}, {speed:g} m/s" + (", grips" if gripped else "")


def run(ctx: StudyContext) -> StudyOutput:
    """Sweep every bat at each swing speed; the worst wood stress and its margin per bat."""
    s = ctx.settings
    ball = load_ball("traditional")
    bats = {n: load_bat(n) for n in BATS}
    makers, ids = {}, {}
    for n, bat in bats.items():
        for v in SWING_SPEEDS_M_S:
            makers[_label(n, v)] = impact_maker(bat, ball, v, s.pitch_speed_m_s, s.mesh, s.grip)
            ids[_label(n, v)] = _ids(n, ball.name, v, s.pitch_speed_m_s, s.grip)
        if s.grip is None:
            label = _label(n, GRIPPED_SWING_M_S, True)
            makers[label] = impact_maker(bat, ball, GRIPPED_SWING_M_S, s.pitch_speed_m_s,
                                         s.mesh, RUBBER_GRIPS)
            ids[label] = _ids(n, ball.name, GRIPPED_SWING_M_S, s.pitch_speed_m_s, RUBBER_GRIPS)
    curves = location_curves(ctx.runner, makers, s.locations_mm, WOOD, "max", ctx.progress,
                             refine=False)
    worst = {label: _worst(c) for label, c in curves.items()}
    checks, margins = [], {}
    for v in SWING_SPEEDS_M_S:
        ash = worst[_label("ash", v)]
        for n in BATS:
            w = worst[_label(n, v)]
            factor = ASH_MOR_PA / w["stress_Pa"]
            barrel = w["barrel_hits_stress_Pa"]
            margins[_label(n, v)] = {**w, "safety_factor": factor,
                                     "gain_vs_ash": ash["stress_Pa"] / w["stress_Pa"] - 1.0,
                                     "barrel_hits_safety_factor":
                                         None if barrel is None else ASH_MOR_PA / barrel}
            checks.append(Check(
                f"{_label(n, v)}: peak wood stress below ash's modulus of rupture "
                f"(103 MPa, USDA Wood Handbook)", "— (no figure in the paper)",
                f"{w['stress_Pa'] / 1e6:.0f} MPa at {w['at_mm']:.0f} mm for a hit at "
                f"{w['impact_mm']:.0f} mm; MOR / stress = {factor:.2f}"
                + ("" if n == "ash" else
                   f" ({pct(100.0 * margins[_label(n, v)]['gain_vs_ash'], 0)} on ash's)")
                + _barrel_text(margins[_label(n, v)]),
                "—", bool(factor >= 1.0)))
    hit = _hit_speed_effect(curves)
    notes = [_gain_note(margins, hit, worst)]
    notes.append("The stress is the beam's bending stress at the outer fibre of the wood "
                 "(under a sleeve, at the wood's turned-down radius), the largest over the "
                 "response window at each node from the grips' end (250 mm) to the barrel "
                 "end. With the rigid pin the handle next to the grips bends harder than in "
                 "rubber grips; the ', grips' rows show the cited grips at 22 m/s.")
    return StudyOutput(
        name=NAME, title=TITLE,
        conditions={"ball": ball.name, "swing_speeds_mps": list(SWING_SPEEDS_M_S),
                    "pitch_speed_mps": s.pitch_speed_m_s, "locations_mm": list(s.locations_mm),
                    "mesh": s.mesh, "modulus_of_rupture_Pa": ASH_MOR_PA,
                    "grip_stiffness_N_m": None if s.grip is None else s.grip.stiffness_N_m},
        rows=curve_rows(curves, ids),
        derived={"worst": worst, "margins": margins, "hit_speed_effect_mps": hit},
        checks=checks, notes=notes, figure=functools.partial(_figure, curves),
    )


def _barrel_text(m: dict) -> str:
    """The barrel hits' margin, when the grid reaches the barrel."""
    f = m["barrel_hits_safety_factor"]
    return "" if f is None else f"; hits from {BARREL_HITS_MM:g} mm out: {f:.2f}"


def _ids(bat: str, ball: str, speed: float, pitch: float, grip) -> dict:
    return {"bat": bat, "ball": ball, "swing_speed_mps": speed, "pitch_speed_mps": pitch,
            "grip_stiffness_N_m": None if grip is None else grip.stiffness_N_m}


def _worst(curve: Curve) -> dict[str, float | None]:
    """The largest wood stress over the grid: value (Pa), where on the bat, which impact;
    and the largest for barrel hits (impacts >= BARREL_HITS_MM)."""
    x, stress = curve.grid(WOOD)
    i = int(np.argmax(stress))
    keep = [o for o, g in zip(curve.outcomes, curve.on_grid, strict=True) if g]
    barrel = x >= BARREL_HITS_MM
    return {"stress_Pa": float(stress[i]), "impact_mm": float(x[i]),
            "at_mm": float(keep[i]["peak_core_bending_stress_at_mm"]),
            "sleeve_or_outer_stress_Pa": float(keep[i][SLEEVE]),
            "barrel_hits_stress_Pa": float(stress[barrel].max()) if barrel.any() else None}


def _hit_speed_effect(curves: dict[str, Curve]) -> dict[str, float]:
    """Largest |hit speed - ash's| (m/s) over the grid, per sleeved bat and swing speed."""
    out = {}
    for v in SWING_SPEEDS_M_S:
        _, ash = curves[_label("ash", v)].grid("hit_speed_mps")
        for n in BATS[1:]:
            _, other = curves[_label(n, v)].grid("hit_speed_mps")
            out[_label(n, v)] = float(np.max(np.abs(other - ash)))
    return out


def _gain_note(margins: dict[str, dict], hit: dict[str, float],
               worst: dict[str, dict]) -> str:
    """The reinforcement's gain in margin beside its effect on hit speed."""
    v = SWING_SPEEDS_M_S[1]
    parts = [f"{n}: MOR / stress {margins[_label(n, v)]['safety_factor']:.2f} against ash's "
             f"{margins[_label('ash', v)]['safety_factor']:.2f} "
             f"({pct(100.0 * margins[_label(n, v)]['gain_vs_ash'], 0)}), hit speed within "
             f"{hit[_label(n, v)]:.2f} m/s of ash's" for n in BATS[1:]]
    text = (f"At {v:g} m/s the sleeve's gain in the wood's margin, beside Fig 8's "
            "'negligible effect on hit speed': " + "; ".join(parts) + ".")
    gripped = {n: worst.get(_label(n, GRIPPED_SWING_M_S, True)) for n in BATS}
    if all(w is not None for w in gripped.values()):
        text += (f" In the cited rubber grips at {GRIPPED_SWING_M_S:g} m/s: " + ", ".join(
            f"{n} {ASH_MOR_PA / w['stress_Pa']:.2f} ({w['stress_Pa'] / 1e6:.0f} MPa at "
            f"{w['at_mm']:.0f} mm)" for n, w in gripped.items()) + ".")
    return text


def _figure(curves: dict[str, Curve]):
    fig, axes = plots.new_figure(len(SWING_SPEEDS_M_S), height=9.0)
    for ax, v in zip(axes, SWING_SPEEDS_M_S, strict=True):
        for i, n in enumerate(BATS):
            col = plots.colour(n, i) if n == "ash" else plots.CYCLE[i % len(plots.CYCLE)]
            x, stress = curves[_label(n, v)].grid(WOOD)
            ax.plot(x, stress / 1e6, "o-", ms=3, color=col, label=n)
            gripped = curves.get(_label(n, v, True))
            if gripped is not None:
                xg, sg = gripped.grid(WOOD)
                ax.plot(xg, sg / 1e6, "--", color=col, label=f"{n}, rubber grips")
        ax.axhline(ASH_MOR_PA / 1e6, color="grey", linestyle=":",
                   label="white ash MOR (Wood Handbook)")
        ax.set_ylabel(f"wood stress (MPa), {v:g} m/s")
        ax.legend(fontsize="x-small")
    plots.location_axis(axes[-1])
    axes[0].set_title("Peak bending stress in the wood along the bat (outside the grips)")
    return fig
