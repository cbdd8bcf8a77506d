"""Fig 8: hit-ball speed vs impact location for the ash, reinforced and both aluminum bats.

The paper: reinforcement changes nothing but very inside hits (slightly higher); aluminum
is markedly higher outside, its sweet spot about 25 mm further toward the barrel, and not
higher (even lower) at 500 mm. A rigid-limit version of ash and aluminum (every modulus x100)
separates what the mass distribution does from what bat flexibility and the hoop mode do.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from solver.ball import load_ball
from solver.bat import load_bat
from solver.shell import barrel_span

from . import plots
from .analysis import value_at
from .common import (
    StudyContext,
    curve_rows,
    extremum_text,
    impact_maker,
    mm,
    pct,
    signed,
    user_bats,
)
from .output import Check, StudyOutput
from .sweeps import Curve, location_curves

NAME = "fig8"
TITLE = ("Fig 8: hit-ball speed vs impact location, ash, reinforced and aluminum bats "
         "(the paper's and the bat-like aluminum-tapered)")
TAKES = frozenset({"--pitch-speed", "--swing-speed", "--locations", "--mesh", "--bat"})
BATS = ("ash", "reinforced", "aluminum", "aluminum-tapered")
RIGID_SCALE = 100.0  # moduli x100: the hit speed is then within 0.2 % of a rigid bat's
PAPER_SWEET_SPOT_MM = 700.0
PAPER_ALUMINUM_SHIFT_MM = 25.0
INSIDE_CHECK_MM = 500.0
ALUMINUM = ("aluminum", "aluminum-tapered")


def _barrel_mm(name: str) -> tuple[float, float]:
    """(start, end) of a hollow catalogue bat's barrel (mm): the shell's span (solver/shell.py)."""
    bat = load_bat(name)
    a, b = barrel_span(np.asarray(bat.profile_x_m), np.asarray(bat.profile_d_m))
    return a * 1e3, b * 1e3


def run(ctx: StudyContext) -> StudyOutput:
    """Sweep the three bats (and the rigid limits) and compare with the paper's statements."""
    s = ctx.settings
    ball = load_ball("traditional")
    bats = {n: load_bat(n) for n in BATS}
    makers = {n: impact_maker(b, ball, s.swing_speed_m_s, s.pitch_speed_m_s, s.mesh)
              for n, b in bats.items()}
    rigid_names = {n: f"{n} (rigid limit)" for n in ("ash", "aluminum")}
    # The aluminum bats with the ring barrel and with none (the beam alone): what the
    # trampoline and its shape do to the sweet spot.
    variants = {f"{n} ({model} barrel)": (n, model) for n in ALUMINUM for model in ("ring", "none")}
    makers.update({label: impact_maker(dataclasses.replace(bats[n], barrel_model=model), ball,
                                       s.swing_speed_m_s, s.pitch_speed_m_s, s.mesh)
                   for label, (n, model) in variants.items()})
    makers.update({rigid_names[n]: impact_maker(bats[n].with_stiffness_scale(RIGID_SCALE), ball,
                                                s.swing_speed_m_s, s.pitch_speed_m_s, s.mesh)
                   for n in rigid_names})
    yours = user_bats(s, makers)
    makers.update({label: impact_maker(b, ball, s.swing_speed_m_s, s.pitch_speed_m_s, s.mesh)
                   for label, b in yours.items()})
    curves = location_curves(ctx.runner, makers, s.locations_mm, "hit_speed_mps", "max",
                             ctx.progress)
    names = {**{n: n for n in BATS}, **{v: k for k, v in rigid_names.items()},
             **{label: n for label, (n, _) in variants.items()},
             **{label: b.name for label, b in yours.items()}}
    ids = {label: {"bat": names[label], "ball": ball.name,
                   "swing_speed_mps": s.swing_speed_m_s, "pitch_speed_mps": s.pitch_speed_m_s}
           for label in curves}
    derived, checks, notes = _compare(curves, rigid_names)
    derived["your_bats"] = {label: _your_bat(curves[label], curves["ash"]) for label in yours}
    return StudyOutput(
        name=NAME, title=TITLE,
        conditions={"ball": ball.name, "swing_speed_mps": s.swing_speed_m_s,
                    "pitch_speed_mps": s.pitch_speed_m_s, "locations_mm": list(s.locations_mm),
                    "mesh": s.mesh, "rigid_limit_moduli_scale": RIGID_SCALE},
        rows=curve_rows(curves, ids), derived=derived, checks=checks, notes=notes,
        figure=functools.partial(_figure, curves, list(yours)),
    )


def _your_bat(curve: Curve, ash: Curve) -> dict:
    """A --bat bat's sweet spot and hit speeds beside ash's."""
    x, v = curve.grid("hit_speed_mps")
    _, w = ash.grid("hit_speed_mps")
    e = curve.extremum
    return {"sweet_spot": None if e is None else e.as_dict(),
            "hit_speed_max_mps": float(v.max()),
            "minus_ash_mps": dict(zip((f"{xi:g}" for xi in x), (v - w).tolist(), strict=True))}


def _compare(curves: dict[str, Curve],
             rigid_names: dict[str, str]) -> tuple[dict, list[Check], list[str]]:
    x, ash = curves["ash"].grid("hit_speed_mps")
    _, rei = curves["reinforced"].grid("hit_speed_mps")
    _, alu = curves["aluminum"].grid("hit_speed_mps")
    spots = {n: curves[n].extremum for n in curves}
    ash_spot = spots["ash"].x_mm
    checks = []
    for n in ("ash", "reinforced"):
        got = spots[n].x_mm
        diff = None if got is None else got - PAPER_SWEET_SPOT_MM
        checks.append(Check(f"sweet spot, {n} (within 25 mm of ~700 mm)", "~700 mm",
                            extremum_text(curves[n]), signed(diff, "mm", 0),
                            None if diff is None else abs(diff) <= 25.0))
    alu_spot = spots["aluminum"].x_mm
    shift = None if alu_spot is None or ash_spot is None else alu_spot - ash_spot
    checks.append(Check("aluminum sweet spot further toward the barrel than ash's",
                        f"+{PAPER_ALUMINUM_SHIFT_MM:.0f} mm",
                        f"{extremum_text(curves['aluminum'])} ({signed(shift, 'mm', 0)})",
                        signed(None if shift is None else shift - PAPER_ALUMINUM_SHIFT_MM, "mm", 0),
                        None if shift is None else shift > 0))
    tap_spot = spots["aluminum-tapered"].x_mm
    tap_shift = None if tap_spot is None or ash_spot is None else tap_spot - ash_spot
    checks.append(Check("aluminum-tapered (Table 1's mass properties, bat-like wall) sweet spot "
                        "further toward the barrel than ash's",
                        f"+{PAPER_ALUMINUM_SHIFT_MM:.0f} mm",
                        f"{extremum_text(curves['aluminum-tapered'])} "
                        f"({signed(tap_shift, 'mm', 0)})",
                        signed(None if tap_shift is None else tap_shift - PAPER_ALUMINUM_SHIFT_MM,
                               "mm", 0),
                        None if tap_shift is None else tap_shift > 0))
    outside = x > (ash_spot if ash_spot is not None else x.max())
    gain = alu[outside] - ash[outside]
    rel = 100 * gain / ash[outside]
    checks.append(Check("aluminum above ash for every outside hit (beyond ash's sweet spot)",
                        "markedly higher",
                        f"mean {signed(float(gain.mean()) if gain.size else None, 'm/s', 2)} "
                        f"({pct(float(rel.mean()) if rel.size else None)}), "
                        f"least {signed(float(gain.min()) if gain.size else None, 'm/s', 2)}",
                        "—", bool(gain.min() > 0) if gain.size else None))
    a500, w500 = value_at(x, alu, INSIDE_CHECK_MM), value_at(x, ash, INSIDE_CHECK_MM)
    d500 = None if a500 is None or w500 is None else a500 - w500
    checks.append(Check("aluminum not above ash at 500 mm (within 0.5 %)", "not higher, "
                        "\"even appears lower\"",
                        "—" if d500 is None else f"{a500:.2f} vs {w500:.2f} m/s",
                        signed(d500, "m/s", 3),
                        None if d500 is None else d500 <= 0.005 * w500))
    far = x >= 600.0
    wide = float(np.max(np.abs(rei[far] - ash[far]) / ash[far]) * 100) if far.any() else None
    inner = float(rei[0] - ash[0])
    checks.append(Check("reinforcement: within 1 % of ash from 600 mm out, higher at the "
                        "innermost point", "negligible; slightly higher for very inside hits",
                        f"max {0 if wide is None else wide:.2f} % from 600 mm; "
                        f"{signed(inner, 'm/s', 2)} at {x[0]:g} mm", "—",
                        None if wide is None else (wide < 1.0 and inner > 0)))
    rigid = {n: spots[label] for n, label in rigid_names.items()}
    derived = {
        "sweet_spots": {n: e.as_dict() for n, e in spots.items() if e is not None},
        "aluminum_minus_ash_sweet_spot_mm": shift,
        "aluminum_tapered_minus_ash_sweet_spot_mm": tap_shift,
        "aluminum_minus_ash_at_500_mps": d500,
        "aluminum_minus_ash_outside_mean_mps": float(gain.mean()) if gain.size else None,
        "reinforced_minus_ash_innermost_mps": inner,
        "reinforced_vs_ash_max_rel_diff_from_600mm_pct": wide,
        "barrels_mm": {n: list(_barrel_mm(n)) for n in ALUMINUM},
        "trampoline": _trampoline(spots, ash_spot),
    }

    def rigid_text(n: str) -> str:
        e = rigid[n]
        return mm(e.x_mm) if e.x_mm is not None else f"at or beyond {e.best_sample_mm:g} mm"

    notes = []
    if shift is not None and shift <= 0:
        notes.append(
            f"Not reproduced: the aluminum sweet spot is {mm(alu_spot)}, {-shift:.0f} mm INSIDE "
            f"ash's {mm(ash_spot)}, not 25 mm outside. Made rigid (moduli x{RIGID_SCALE:g}), "
            f"the bats' best points are {rigid_text('aluminum')} (aluminum) and "
            f"{rigid_text('ash')} (ash): the aluminum bat's mass distribution alone (knob "
            "and end-cap masses, thin handle) would move its sweet spot outward, as the paper "
            "says; its flexible handle (f2/f1 = 5.9) pulls it back.")
    notes.append(_disagreement(derived["trampoline"], derived["barrels_mm"]))
    return derived, checks, notes


def _trampoline(spots: dict, ash_spot: float | None) -> dict:
    """Per aluminum bat: sweet spot (mm) with no barrel, the ring and the shell, and vs ash."""
    out = {}
    for n in ALUMINUM:
        at = {"none": spots[f"{n} (none barrel)"].x_mm, "ring": spots[f"{n} (ring barrel)"].x_mm,
              "shell": spots[n].x_mm}
        out[n] = {"sweet_spot_mm": at,
                  "beam_minus_ash_mm": None if None in (at["none"], ash_spot)
                  else at["none"] - ash_spot,
                  "moved_by_mm": {m: None if None in (at[m], at["none"]) else at[m] - at["none"]
                                  for m in ("ring", "shell")}}
    return out


def _disagreement(tramp: dict, barrels: dict) -> str:
    """The paper's data against its physics, with the model's numbers (Fig 8)."""
    def d(x: float | None) -> str:
        return "—" if x is None else f"{x:+.0f}"

    t = tramp["aluminum"]
    u = tramp["aluminum-tapered"]
    span = {n: barrels[n][1] - barrels[n][0] for n in barrels}
    return (
        "Where the paper's data and its physics disagree: with Table 1's aluminum mass "
        "properties the beam alone (no barrel trampoline) puts the aluminum sweet spot "
        f"{d(t['beam_minus_ash_mm'])} mm from ash's (the paper's own bat, 0.69 mm handle) and "
        f"{d(u['beam_minus_ash_mm'])} mm (aluminum-tapered, the same mass properties on a "
        "bat-like wall), i.e. inside wood's, against the paper's +25 mm. The barrel's "
        f"trampoline then moves it by {d(t['moved_by_mm']['shell'])} mm with the shell and "
        f"{d(t['moved_by_mm']['ring'])} mm with the ring over the paper's bat's "
        f"{span['aluminum']:.0f} mm barrel, and by {d(u['moved_by_mm']['shell'])} mm (shell) "
        f"and {d(u['moved_by_mm']['ring'])} mm (ring) over aluminum-tapered's "
        f"{span['aluminum-tapered']:.0f} mm barrel: not enough to put aluminum's sweet spot "
        "25 mm outside wood's with these mass properties.")


def _figure(curves: dict[str, Curve], yours: list[str]):
    fig, (ax, dax) = plots.new_figure(2, height=6.2, ratios=(2.2, 1.0))
    for i, n in enumerate((*BATS, *yours)):
        c = curves[n]
        col = plots.colour(n) if n in BATS else plots.user_colour(yours.index(n))
        x, v = c.grid("hit_speed_mps")
        # Reinforced is drawn dashed: it lies on ash's curve from 600 mm out.
        ax.plot(x, v, "o--" if n == "reinforced" else "o-", ms=3, color=col, label=n,
                zorder=3 - i)
        e = c.extremum
        if e is not None and e.x_mm is not None:
            ax.plot([e.x_mm], [e.value], "v", ms=9, color=col)
            plots.mark_x(ax, e.x_mm, col)
    ax.set_ylabel("hit-ball speed (m/s)")
    plots.mph_axis(ax)
    ax.set_title("Hit-ball speed vs location (triangles: sweet spots)")
    ax.legend(loc="lower center")
    x, ash = curves["ash"].grid("hit_speed_mps")
    for n in ("reinforced", *ALUMINUM, *yours):
        _, v = curves[n].grid("hit_speed_mps")
        col = plots.colour(n) if n in BATS else plots.user_colour(yours.index(n))
        dax.plot(x, v - ash, "o-", ms=3, color=col, label=f"{n} − ash")
    dax.axhline(0.0, color="k", linewidth=0.8)
    dax.axvline(INSIDE_CHECK_MM, color="grey", linestyle="--", linewidth=0.8)
    dax.set_ylabel("difference (m/s)")
    dax.legend(loc="upper left", fontsize="small")
    plots.location_axis(dax)
    return fig
