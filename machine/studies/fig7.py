"""Fig 7: the traditional and the synthetic ball on the ash bat, hit speed vs location.

The paper: the synthetic ball performs like the traditional one for inside hits (knob to
sweet spot) and significantly lower for outside hits (sweet spot to barrel end), from a
higher rate-dependent dissipation of its rubber. To say why the model does what it does,
the study also fires both balls at the rigid load cell at the approach speed of the sweet
spot (their own restitution) and reports the bat's vibration energy per impact.
"""

from __future__ import annotations

import functools

import numpy as np

from solver.ball import load_ball
from solver.bat import load_bat

from . import plots
from .common import StudyContext, curve_rows, extremum_text, impact_maker, pct
from .output import Check, StudyOutput
from .points import WallPoint
from .sweeps import Curve, location_curves

NAME = "fig7"
TITLE = "Fig 7: traditional vs synthetic ball on the ash bat, hit-ball speed vs location"
TAKES = frozenset({"--pitch-speed", "--swing-speed", "--locations", "--mesh"})
BALLS = ("traditional", "synthetic")
SIMILAR_PCT = 5.0  # "similar": the mean difference within 5 %
LOWER_PCT = 3.0  # "significantly lower": lower by more than 3 % on average


def run(ctx: StudyContext) -> StudyOutput:
    """Sweep both balls; compare inside and outside the traditional ball's sweet spot."""
    s = ctx.settings
    bat = load_bat("ash")
    balls = {n: load_ball(n) for n in BALLS}
    makers = {n: impact_maker(bat, b, s.swing_speed_m_s, s.pitch_speed_m_s, s.mesh)
              for n, b in balls.items()}
    curves = location_curves(ctx.runner, makers, s.locations_mm, "hit_speed_mps", "max",
                             ctx.progress)
    ids = {n: {"bat": bat.name, "ball": n, "swing_speed_mps": s.swing_speed_m_s,
               "pitch_speed_mps": s.pitch_speed_m_s} for n in BALLS}
    x, trad = curves["traditional"].grid("hit_speed_mps")
    _, syn = curves["synthetic"].grid("hit_speed_mps")
    spot = curves["traditional"].extremum
    split = spot.x_mm if spot is not None and spot.x_mm is not None else float(np.median(x))
    rel = 100 * (syn - trad) / trad
    inside, outside = x < split, x > split
    mean_in = float(rel[inside].mean()) if inside.any() else None
    mean_out = float(rel[outside].mean()) if outside.any() else None
    checks = [
        Check(f"inside hits (< {split:.0f} mm): synthetic similar to traditional (mean within "
              f"{SIMILAR_PCT:g} %)", "similar", f"mean {pct(mean_in)}",
              "—", None if mean_in is None else abs(mean_in) <= SIMILAR_PCT),
        Check(f"outside hits (> {split:.0f} mm): synthetic lower (mean below -{LOWER_PCT:g} %)",
              "significantly lower", f"mean {pct(mean_out)}", "—",
              None if mean_out is None else mean_out < -LOWER_PCT),
    ]
    for n in BALLS:
        checks.append(Check(f"sweet spot with the {n} ball", "—", extremum_text(curves[n]), "—",
                            None))
    # Why: each ball's own restitution at the sweet spot's approach speed, and how much of
    # the energy the bat's vibration takes outside.
    omega = curves["traditional"].outcomes[0]["bat_omega_before_rad_s"]
    approach = round(s.pitch_speed_m_s + omega * (split * 1e-3 - bat.pivot_m), 1)
    walls = ctx.runner.run([WallPoint(balls[n], approach, s.mesh) for n in BALLS], ctx.progress)
    wall_cor = {n: w["cor"] for n, w in zip(BALLS, walls, strict=True)}
    far = int(np.argmax(x))
    vib = {n: float(curves[n].grid("energy_bat_vibration_J")[1][far]) for n in BALLS}
    contact = {n: float(np.median(curves[n].grid("contact_time_ms")[1])) for n in BALLS}
    derived = {
        "sweet_spots": {n: c.extremum.as_dict() for n, c in curves.items() if c.extremum},
        "inside_mean_rel_diff_pct": mean_in,
        "outside_mean_rel_diff_pct": mean_out,
        "split_mm": split,
        "wall_cor_at_approach_speed": {"speed_mps": approach, **wall_cor},
        "bat_vibration_J_at_outermost": {"location_mm": float(x[far]), **vib},
        "median_contact_time_ms": contact,
    }
    notes = []
    if not (checks[0].reproduced and checks[1].reproduced):
        d_cor = wall_cor["synthetic"] - wall_cor["traditional"]
        alike = abs(d_cor) < 0.03
        text = (
            f"Not reproduced with Table 3's constants: the synthetic ball is {pct(mean_in)} "
            f"inside and {pct(mean_out)} outside on average. On the rigid load cell at the "
            f"sweet spot's approach speed ({approach:g} m/s) the balls' COR is "
            f"{wall_cor['traditional']:.3f} (traditional) and {wall_cor['synthetic']:.3f} "
            "(synthetic)")
        text += (": they restitute alike, so the ball's own dissipation does not make the "
                 "synthetic one worse." if alike else ".")
        if vib["synthetic"] < vib["traditional"]:
            text += (
                f" What differs is the contact: {contact['synthetic']:.2f} ms against "
                f"{contact['traditional']:.2f} ms. The soft synthetic ball's long pulse excites "
                f"the bat's bending modes less (at {x[far]:g} mm the bat's vibration takes "
                f"{vib['synthetic']:.2f} J with it, {vib['traditional']:.2f} J with the "
                "traditional ball), so off the sweet spot it loses less to the bat.")
        loss = {n: balls[n].peak_loss_factor() for n in BALLS}
        text += (" Where the paper's data and its physics disagree: Table 3 makes the synthetic "
                 f"ball the LESS lossy one, its peak shear loss factor {loss['synthetic']:.2f} "
                 f"against the traditional ball's {loss['traditional']:.2f} ((G0 - Ginf) / "
                 "(2 sqrt(G0 Ginf)) of Eq 1), so no model with those constants makes it lower "
                 "outside by its own dissipation; the paper's rate-dependent loss would need a "
                 "synthetic ball more dissipative at these strain rates than Table 3 makes it.")
        derived["peak_loss_factor"] = loss
        notes.append(text)
    rows = curve_rows(curves, ids)
    rows += [{"series": f"{n} on the load cell", "ball": n, "speed_mps": approach,
              **w.values} for n, w in zip(BALLS, walls, strict=True)]
    return StudyOutput(
        name=NAME, title=TITLE,
        conditions={"bat": bat.name, "swing_speed_mps": s.swing_speed_m_s,
                    "pitch_speed_mps": s.pitch_speed_m_s, "locations_mm": list(s.locations_mm),
                    "mesh": s.mesh},
        rows=rows, derived=derived, checks=checks, notes=notes,
        figure=functools.partial(_figure, curves, split),
    )


def _figure(curves: dict[str, Curve], split: float):
    fig, (ax, dax) = plots.new_figure(2, height=5.8, ratios=(2.2, 1.0))
    for i, n in enumerate(BALLS):
        c = curves[n]
        col = plots.colour(n, i)
        x, v = c.grid("hit_speed_mps")
        ax.plot(x, v, "o-", ms=3, color=col, label=f"{n} ball")
        e = c.extremum
        if e is not None and e.x_mm is not None:
            ax.plot([e.x_mm], [e.value], "v", ms=8, color=col)
    ax.axvline(split, color="grey", linestyle=":", label="inside | outside")
    ax.set_ylabel("hit-ball speed (m/s)")
    plots.mph_axis(ax)
    ax.set_title("Ash bat (triangles: sweet spots)")
    ax.legend(loc="lower center")
    x, trad = curves["traditional"].grid("hit_speed_mps")
    _, syn = curves["synthetic"].grid("hit_speed_mps")
    dax.plot(x, 100 * (syn - trad) / trad, "o-", ms=3, color=plots.colour("synthetic"))
    dax.axhline(0.0, color="k", linewidth=0.8)
    dax.axvline(split, color="grey", linestyle=":")
    dax.set_ylabel("synthetic vs\ntraditional (%)")
    plots.location_axis(dax)
    return fig
