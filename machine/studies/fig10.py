"""Fig 10: hit-ball speed vs aluminum wall at constant swing speed and at constant power.

The paper: at the same swing speed (omega = 49 rad/s, 31 m/s at the 6-in point) a thicker
wall hits faster; with the same power (3.2 kW over 180 degrees) a thicker, heavier bat swings
slower and hits slower: the two bases give opposite trends. The constant-power trend depends
on the pitch speed (omega scales as I^(-1/3), the pitch's share of the hit speed grows with
the bat's inertia), so the study reports it at the chosen pitch speed and at half and one
and a half times it.
"""

from __future__ import annotations

import functools

import numpy as np

from solver.ball import load_ball
from solver.bat import load_bat
from solver.inertia import mass_properties

from . import plots
from .common import StudyContext, outcome_fields, pct
from .output import Check, StudyOutput
from .points import ImpactPoint
from .settings import (
    FIG10_OMEGA_RAD_S,
    FIG10_PAPER_POWER_W,
    FIG10_SWING_ANGLE_RAD,
    NOMINAL_WALL_MM,
)
from .swingbasis import omega_at_power, power_for, swing_speed
from .wallscale import wall_family

NAME = "fig10"
TITLE = "Fig 10: hit-ball speed vs aluminum wall, constant swing speed vs constant power"
TAKES = frozenset({"--pitch-speed", "--location", "--walls", "--mesh"})
BASES = ("constant speed", "constant power")
SENSITIVITY = (0.5, 1.5)  # pitch-speed multiples at which the trends are also reported


def _slope(walls: list[float], speeds: list[float]) -> float | None:
    """Least-squares slope of hit speed against wall (m/s per mm)."""
    return float(np.polyfit(walls, speeds, 1)[0]) if len(walls) > 1 else None


def _monotone(speeds: list[float], sign: int) -> bool | None:
    if len(speeds) < 2:
        return None
    return bool(np.all(sign * np.diff(speeds) > 0))


def run(ctx: StudyContext) -> StudyOutput:
    """Both bases at every wall, at the pitch speed and at the sensitivity pitch speeds."""
    s = ctx.settings
    ball = load_ball("traditional")
    nominal = load_bat("aluminum")
    i0 = mass_properties(nominal).moi_pivot_kgm2
    power = power_for(i0, FIG10_OMEGA_RAD_S, FIG10_SWING_ANGLE_RAD)
    bats = wall_family(nominal, s.walls_mm)
    moi = {t: mass_properties(b).moi_pivot_kgm2 for t, b in bats.items()}
    omega = {("constant speed", t): FIG10_OMEGA_RAD_S for t in bats}
    omega.update({("constant power", t): omega_at_power(moi[t], i0, FIG10_OMEGA_RAD_S)
                  for t in bats})
    pitches = [s.pitch_speed_m_s] + sorted({round(f * s.pitch_speed_m_s, 3) for f in SENSITIVITY}
                                           - {s.pitch_speed_m_s})
    keys = [(vp, basis, t) for vp in pitches for basis in BASES for t in bats]
    points = [ImpactPoint(bats[t], ball, s.location_mm * 1e-3,
                          swing_speed(bats[t], omega[(basis, t)]), vp, s.mesh)
              for vp, basis, t in keys]
    outcomes = dict(zip(keys, ctx.runner.run(points, ctx.progress), strict=True))
    walls = list(bats)
    curve = {(vp, b): [outcomes[(vp, b, t)]["hit_speed_mps"] for t in walls]
             for vp in pitches for b in BASES}
    slopes = {f"{vp:g}": {b: _slope(walls, curve[(vp, b)]) for b in BASES} for vp in pitches}
    vp0 = s.pitch_speed_m_s
    checks = [
        Check(f"constant speed (omega = {FIG10_OMEGA_RAD_S:g} rad/s): hit speed rises with the "
              "wall (at every step)", "rises", _trend_text(walls, curve[(vp0, "constant speed")]),
              f"slope {slopes[f'{vp0:g}']['constant speed'] or 0:+.2f} m/s per mm",
              _monotone(curve[(vp0, "constant speed")], +1)),
        Check("constant power (same power over 180°): hit speed falls with the wall (at every "
              "step)", "falls", _trend_text(walls, curve[(vp0, "constant power")]),
              f"slope {slopes[f'{vp0:g}']['constant power'] or 0:+.2f} m/s per mm",
              _monotone(curve[(vp0, "constant power")], -1)),
        Check(f"power to reach omega = {FIG10_OMEGA_RAD_S:g} rad/s in 180° (nominal "
              f"{NOMINAL_WALL_MM:g} mm bat; within 5 %)", f"{FIG10_PAPER_POWER_W / 1e3:.1f} kW",
              f"{power / 1e3:.2f} kW (I = {i0:.4f} kg m²)",
              pct(100 * (power / FIG10_PAPER_POWER_W - 1)),
              abs(power / FIG10_PAPER_POWER_W - 1) <= 0.05),
    ]
    reversal = _reversal(pitches, slopes)
    derived = {
        "power_W": power, "nominal_moi_kgm2": i0, "swing_angle_deg": 180.0,
        "omega_rad_s": {b: {f"{t:g}": omega[(b, t)] for t in walls} for b in BASES},
        "mass_g": {f"{t:g}": mass_properties(bats[t]).mass_kg * 1e3 for t in walls},
        "moi_pivot_kgm2": {f"{t:g}": moi[t] for t in walls},
        "slope_mps_per_mm": slopes,
        "constant_power_reversal_pitch_mps_extrapolated": reversal,
    }
    rows = []
    for (vp, basis, t), o in outcomes.items():
        rows.append({"wall_mm": t, "basis": basis, "pitch_speed_mps": vp,
                     "omega_rad_s": omega[(basis, t)],
                     "swing_speed_mps": swing_speed(bats[t], omega[(basis, t)]),
                     "mass_g": derived["mass_g"][f"{t:g}"], "moi_pivot_kgm2": moi[t],
                     "location_mm": s.location_mm, **outcome_fields(o)})
    notes = [_sensitivity_note(pitches, slopes, reversal, curve)]
    return StudyOutput(
        name=NAME, title=TITLE,
        conditions={"bat": "aluminum (wall table scaled by t / 3 mm)", "ball": ball.name,
                    "location_mm": s.location_mm, "pitch_speed_mps": vp0,
                    "constant_speed_omega_rad_s": FIG10_OMEGA_RAD_S,
                    "constant_speed_swing_mps": round(swing_speed(nominal, FIG10_OMEGA_RAD_S), 3),
                    "power_W": round(power, 1),
                    "sensitivity_pitch_speeds_mps": pitches[1:], "walls_mm": walls,
                    "mesh": s.mesh},
        rows=rows, derived=derived, checks=checks, notes=notes,
        figure=functools.partial(_figure, walls, pitches, curve),
    )


def _trend_text(walls: list[float], speeds: list[float]) -> str:
    return (" → ".join(f"{v:.2f}" for v in speeds) + " m/s over "
            + ", ".join(f"{t:g}" for t in walls) + " mm")


def _reversal(pitches: list[float], slopes: dict) -> float | None:
    """Pitch speed (m/s) at which the constant-power slope would change sign, linearly
    extrapolated from the computed pitch speeds; None if it cannot be told."""
    vals = [slopes[f"{vp:g}"]["constant power"] for vp in pitches]
    if len(pitches) < 2 or any(v is None for v in vals):
        return None
    b, a = np.polyfit(pitches, vals, 1)
    if b == 0 or -a / b <= 0:
        return None
    return float(-a / b)


def _sensitivity_note(pitches: list[float], slopes: dict, reversal: float | None,
                      curve: dict) -> str:
    parts = ", ".join(f"{slopes[f'{vp:g}']['constant power']:+.2f} m/s per mm at {vp:g} m/s"
                      for vp in pitches)
    text = (f"The constant-power trend depends on the pitch speed; reported here at "
            f"{pitches[0]:g} m/s (the default: the paper states none). Its slope: {parts}.")
    bent = [vp for vp in pitches if not _monotone(curve[(vp, "constant power")], -1)]
    if bent:
        text += (" At " + ", ".join(f"{vp:g}" for vp in bent) + " m/s it does not fall at "
                 "every step: the thinnest walls already gain from the heavier bat.")
    if reversal is not None:
        text += (f" Extrapolated linearly, it would change sign at a pitch speed of about "
                 f"{reversal:.0f} m/s (not computed).")
    return text


def _figure(walls: list[float], pitches: list[float], curve: dict):
    fig, (ax,) = plots.new_figure(1, height=4.6, sharex=False)
    styles = {"constant speed": ("o-", "#1f77b4"), "constant power": ("s-", "#d62728")}
    for i, vp in enumerate(pitches):
        for b in BASES:
            marker, col = styles[b]
            if i == 0:
                ax.plot(walls, curve[(vp, b)], marker, color=col, ms=5,
                        label=f"{b}, pitch {vp:g} m/s")
                continue
            # The sensitivity curves: faint, labelled at their right end, not in the legend.
            ax.plot(walls, curve[(vp, b)], marker.replace("-", ":"), color=col, alpha=0.45,
                    ms=3)
            ax.annotate(f"{vp:g} m/s", (walls[-1], curve[(vp, b)][-1]), xytext=(4, 0),
                        textcoords="offset points", va="center", fontsize="x-small",
                        color=col)
    if len(pitches) > 1:
        ax.plot([], [], ":", color="grey", label="dotted: other pitch speeds")
    ax.axvline(NOMINAL_WALL_MM, color="grey", linestyle=":", linewidth=1)
    ax.set_xlabel("aluminum barrel wall t (mm)")
    ax.set_ylabel("hit-ball speed (m/s)")
    plots.mph_axis(ax)
    ax.set_title(f"omega = {FIG10_OMEGA_RAD_S:g} rad/s, or the same power over 180°")
    span = walls[-1] - walls[0]
    ax.set_xlim(walls[0] - 0.05 * span, walls[-1] + 0.15 * span)  # room for the end labels
    fig.legend(loc="outside lower center", ncols=3, fontsize="small")
    return fig
