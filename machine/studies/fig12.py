"""Fig 12: the maximum pivot reaction vs impact location, ash and reinforced bats.

The paper: for the ash bat the reaction is smallest for an impact at 690 mm, near the
pendulum COP of Eq 8 (675 mm, from the measured period); the reinforced bat's minimum is
elsewhere, which Eq 8 cannot explain; and the sweet spot lies 5-25 mm outside the COP.

Each bat is swept with the rigid pin and with the cited rubber grips (solver/grip.py, or
--grip-stiffness/--grip-damping), and each sweep gives the raw maximum reaction over the
response window and the maximum of the reaction low-passed at --reaction-cutoff (300 Hz,
2nd-order Butterworth, zero phase): the report says which of the four the paper's 690 mm
matches. The grips are not tuned to the paper.
"""

from __future__ import annotations

import functools

from solver.ball import load_ball
from solver.bat import load_bat
from solver.grip import RUBBER_GRIPS
from solver.inertia import mass_properties
from solver.summary import paper_values

from . import plots
from .common import (
    StudyContext,
    curve_rows,
    extremum_text,
    impact_maker,
    mm,
    signed,
    user_bats,
)
from .modenodes import outer_nodes
from .output import Check, StudyOutput
from .sweeps import Curve, location_curves

NAME = "fig12"
TITLE = "Fig 12: maximum pivot reaction vs impact location, ash and reinforced bats"
TAKES = frozenset({"--pitch-speed", "--swing-speed", "--locations", "--mesh", "--bat",
                   "--grip-stiffness", "--grip-damping", "--reaction-cutoff"})
BATS = ("ash", "reinforced")
PAPER_MIN_MM = 690.0
PAPER_SWEET_SPOT_OUTSIDE_COP_MM = (5.0, 25.0)
RAW = "pivot_reaction_max_N"
FILTERED = "pivot_reaction_filtered_max_N"
# The four variants of each paper bat: (label suffix, gripped?, key).
VARIANTS = (("", False, RAW), (" filtered", False, FILTERED), (" gripped", True, RAW),
            (" gripped filtered", True, FILTERED))


def run(ctx: StudyContext) -> StudyOutput:
    """Sweep both bats for the reaction's minimum and ash for its sweet spot; compare with Eq 8."""
    s = ctx.settings
    ball = load_ball("traditional")
    bats = {n: load_bat(n) for n in BATS}
    grip = RUBBER_GRIPS if s.grip is None else s.grip
    cut = s.reaction_cutoff_hz
    makers = {n: impact_maker(b, ball, s.swing_speed_m_s, s.pitch_speed_m_s, s.mesh,
                              cutoff_hz=cut) for n, b in bats.items()}
    yours = user_bats(s, makers)
    makers.update({label: impact_maker(b, ball, s.swing_speed_m_s, s.pitch_speed_m_s, s.mesh,
                                       cutoff_hz=cut) for label, b in yours.items()})
    curves = location_curves(ctx.runner, makers, s.locations_mm, RAW, "min", ctx.progress)
    variants: dict[str, dict] = {RAW: {}, FILTERED: {}}
    for n, b in bats.items():
        for suffix, gripped, key in VARIANTS[1:]:
            variants[key][n + suffix] = impact_maker(
                b, ball, s.swing_speed_m_s, s.pitch_speed_m_s, s.mesh,
                grip if gripped else None, cut)
    for key, group in variants.items():
        curves.update(location_curves(ctx.runner, group, s.locations_mm, key, "min",
                                      ctx.progress))
    # The same ash points, refined around the hit speed's peak instead (shared with fig8).
    speed = location_curves(ctx.runner, {"ash": makers["ash"]}, s.locations_mm, "hit_speed_mps",
                            "max", ctx.progress)["ash"]
    cop = {n: mass_properties(b).cop_m * 1e3 for n, b in {**bats, **yours}.items()}
    paper_cop = paper_values()["cop"]["ash"]["cop_mm"]
    lows = {n: curves[n].extremum for n in BATS}
    ash_min = lows["ash"].x_mm if lows["ash"] else None
    rei_min = lows["reinforced"].x_mm if lows["reinforced"] else None
    d_min = None if ash_min is None or rei_min is None else rei_min - ash_min
    d_cop = cop["reinforced"] - cop["ash"]
    spot = speed.extremum.x_mm if speed.extremum else None
    outside = None if spot is None else spot - cop["ash"]
    lo, hi = PAPER_SWEET_SPOT_OUTSIDE_COP_MM
    held = f"grips {grip.stiffness_N_m / 1e6:.2f} MN/m, {grip.damping_N_s_m:.0f} N s/m"
    ash_minima = {suffix: _min_of(curves["ash" + suffix]) for suffix, _, _ in VARIANTS}
    words = {"": "raw, rigid pin", " filtered": f"filtered at {cut:g} Hz, rigid pin",
             " gripped": f"raw, {held}", " gripped filtered": f"filtered at {cut:g} Hz, {held}"}
    checks = [
        Check(f"ash: the maximum pivot reaction ({words[suffix]}) is smallest near 690 mm "
              "(within 25 mm)", mm(PAPER_MIN_MM), extremum_text(curves["ash" + suffix]),
              signed(None if x is None else x - PAPER_MIN_MM, "mm", 0),
              None if x is None else abs(x - PAPER_MIN_MM) <= 25.0)
        for suffix, x in ash_minima.items()
    ] + [
        Check("ash: pendulum COP of Eq 8 (within 5 mm)", mm(paper_cop), mm(cop["ash"], 1),
              signed(cop["ash"] - paper_cop, "mm", 1), abs(cop["ash"] - paper_cop) <= 5.0),
        Check("reinforced: the minimum moves (> 5 mm), and not as Eq 8's COP does (> 5 mm "
              "apart)", "moves; Eq 8 cannot explain it",
              f"minimum {extremum_text(curves['reinforced'])} ({signed(d_min, 'mm', 0)}; within "
              f"2 % from {_flat_bottom(curves['reinforced'])[0]:g} to "
              f"{_flat_bottom(curves['reinforced'])[1]:g} mm); "
              f"COP {cop['reinforced']:.1f} mm ({signed(d_cop, 'mm', 1)})", "—",
              None if d_min is None else abs(d_min) > 5.0 and abs(d_min - d_cop) > 5.0),
        *(_moves_check(curves, suffix, words[suffix], d_cop)
          for suffix in (" filtered", " gripped filtered")),
        Check("ash: the sweet spot lies 5-25 mm outside the COP", f"{lo:g}-{hi:g} mm",
              f"{mm(spot)} − {cop['ash']:.0f} mm = {signed(outside, 'mm', 0)}", "—",
              None if outside is None else lo <= outside <= hi),
    ]
    notes = [_which_matches(ash_minima, words)]
    if ash_min is not None and abs(ash_min - PAPER_MIN_MM) > 25.0:
        notes.append(
            f"Not reproduced: the ash bat's minimum is at {ash_min:.0f} mm, not 690 mm, and "
            f"not at its COP ({cop['ash']:.0f} mm). With the bat pinned rigidly at the pivot, "
            "the maximum over the 2 ms response window is set by the vibration the impact "
            "leaves, not by the rigid-body reaction that vanishes at the COP. The outermost "
            "nodes of the pinned bending modes are at "
            + ", ".join(f"{x:.0f} mm ({f:.0f} Hz)" for f, x in outer_nodes(bats["ash"]))
            + "; the minimum lies just beyond the last of them. The window is the solver's "
            "RESPONSE_WINDOW_S; the filtered rows keep the rigid-body part of the reaction.")
    if d_min is not None and abs(d_min) <= 5.0:
        shifts = ", ".join(f"{r - a:+.1f} mm" for (_, a), (_, r) in
                           zip(outer_nodes(bats["ash"]), outer_nodes(bats["reinforced"]),
                               strict=False))
        notes.append(f"Not reproduced: the reinforced bat's minimum is only {d_min:+.0f} mm from "
                     f"ash's, while Eq 8 moves the COP by {d_cop:+.1f} mm. The model's minimum "
                     "follows the mode nodes, and the handle sleeve moves them little "
                     f"({shifts} for the first three).")
    if outside is not None and not lo <= outside <= hi:
        notes.append(f"The model's ash sweet spot ({spot:.0f} mm) is {outside:.0f} mm outside "
                     f"its COP, a little beyond the paper's 5-25 mm.")
    bat_names = {**{n: n for n in BATS}, **{label: b.name for label, b in yours.items()}}
    bat_names.update({n + suffix: n for n in BATS for suffix, _, _ in VARIANTS})
    ids = {n: {"bat": bat_names[n], "ball": ball.name, "swing_speed_mps": s.swing_speed_m_s,
               "pitch_speed_mps": s.pitch_speed_m_s,
               "grip_stiffness_N_m": grip.stiffness_N_m if "gripped" in n else None,
               "grip_damping_N_s_m": grip.damping_N_s_m if "gripped" in n else None,
               "reaction_cutoff_hz": cut} for n in curves}
    return StudyOutput(
        name=NAME, title=TITLE,
        conditions={"ball": ball.name, "swing_speed_mps": s.swing_speed_m_s,
                    "pitch_speed_mps": s.pitch_speed_m_s, "locations_mm": list(s.locations_mm),
                    "mesh": s.mesh, "grip_stiffness_N_m": grip.stiffness_N_m,
                    "grip_damping_N_s_m": grip.damping_N_s_m, "reaction_cutoff_hz": cut},
        rows=curve_rows({**curves, "ash (hit-speed refinement)": speed},
                        {**ids, "ash (hit-speed refinement)": ids["ash"]}),
        derived={"minima": {n: c.extremum.as_dict() for n, c in curves.items() if c.extremum},
                 "ash_minima_mm": {"ash" + k: v for k, v in ash_minima.items()},
                 "flat_bottom_mm": {n: _flat_bottom(c, RAW if n in makers else FILTERED
                                                    if "filtered" in n else RAW)
                                    for n, c in curves.items()},
                 "cop_mm": cop, "paper_cop_mm": paper_cop, "ash_sweet_spot_mm": spot,
                 "sweet_spot_minus_cop_mm": outside},
        checks=checks, notes=notes,
        figure=functools.partial(_figure, curves, cop, paper_cop, list(yours)),
    )


def _moves_check(curves: dict[str, Curve], suffix: str, what: str, d_cop: float) -> Check:
    """The reinforced bat's minimum moves, and not as the COP does, for one variant."""
    ash, rei = _min_of(curves["ash" + suffix]), _min_of(curves["reinforced" + suffix])
    d = None if ash is None or rei is None else rei - ash
    return Check(f"reinforced ({what}): the minimum moves (> 5 mm), and not as Eq 8's COP "
                 "does (> 5 mm apart)", "moves; Eq 8 cannot explain it",
                 f"minimum {extremum_text(curves['reinforced' + suffix])} "
                 f"({signed(d, 'mm', 0)}); COP {signed(d_cop, 'mm', 1)}", "—",
                 None if d is None else abs(d) > 5.0 and abs(d - d_cop) > 5.0)


def _min_of(curve: Curve) -> float | None:
    """The curve's minimum location (mm), or None."""
    return None if curve.extremum is None else curve.extremum.x_mm


def _which_matches(minima: dict[str, float | None], words: dict[str, str]) -> str:
    """The note that says which reaction's minimum the paper's 690 mm matches."""
    known = {k: x for k, x in minima.items() if x is not None}
    listed = "; ".join(f"{words[k]}: {x:.0f} mm ({x - PAPER_MIN_MM:+.0f} mm)"
                       for k, x in known.items())
    if not known:
        return "No minimum of the ash bat's reaction was found on the grid."
    best = min(known, key=lambda k: abs(known[k] - PAPER_MIN_MM))
    return (f"The ash bat's minimum against the paper's 690 mm: {listed}. The paper's minimum "
            f"matches the {words[best]} reaction best; the raw maximum is set by the "
            "high modes' vibration, which a load cell's conditioning does not pass.")


def _flat_bottom(curve: Curve, key: str = RAW) -> list[float]:
    """[first, last] evaluated location (mm) within 2 % of the curve's smallest value."""
    x = curve.x_mm
    r = curve.values(key)
    near = [xi for xi, ri in zip(x, r, strict=True) if ri <= 1.02 * r.min()]
    return [min(near), max(near)]


def _figure(curves: dict[str, Curve], cop: dict[str, float], paper_cop: float,
            yours: list[str]):
    fig, axes = plots.new_figure(2, height=7.6)
    for ax, key, what in ((axes[0], RAW, "raw"), (axes[1], FILTERED, "filtered")):
        for n in (*BATS, *yours):
            col = plots.user_colour(yours.index(n)) if n in yours else plots.colour(n)
            for suffix, gripped, variant_key in VARIANTS:
                c = curves.get(n + suffix)
                if variant_key != key:
                    continue
                style, pivot = ("--", "grips") if gripped else ("-", "rigid pin")
                if c is None:
                    continue
                x, r = c.grid(key)
                ax.plot(x, r / 1e3, "o" + style, ms=3, color=col, label=f"{n}, {pivot}")
                e = c.extremum
                if e is not None and e.x_mm is not None:
                    ax.plot([e.x_mm], [e.value / 1e3], "^", ms=9, color=col)
            if key == RAW:
                plots.mark_x(ax, cop[n], col, f"COP (Eq 8), {n}", style="-.")
        plots.mark_x(ax, PAPER_MIN_MM, "grey", "paper: minimum, ash", style="--")
        plots.mark_x(ax, paper_cop, "grey", "paper: COP, ash", style=":")
        ax.set_ylabel(f"maximum pivot reaction, {what} (kN)")
        ax.legend(fontsize="x-small")
    plots.location_axis(axes[1])
    axes[0].set_title("Traditional ball (triangles: minima; dashed: rubber grips)")
    return fig
