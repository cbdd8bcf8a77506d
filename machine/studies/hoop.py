"""Study `hoop`: the barrel as one ring mode or as Flügge shell modes, against the barrel wall.

For the aluminum bat's wall family (wallscale.py, 2-4 mm) and the bat-like aluminum-tapered
bat at its own wall, with barrel_model = "ring" and "shell": the stationary-bat BBCOR
(ASTM F2219: bat at rest, `mlb` ball at 60.8 m/s, the highest COR on a 640-760 mm grid),
the hit speed at the study location (swing and pitch speeds of the studies), and the
barrel's (2,1) frequency against the 1-3 kHz measured on hollow bats (Russell 2017: hoop
modes of hollow bats 1000-2500 Hz, an aluminum bat's ping at 2200 Hz).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from solver.ball import load_ball
from solver.bat import Bat, load_bat

from . import plots
from .common import StudyContext
from .output import Check, StudyOutput
from .points import ImpactPoint
from .wallscale import wall_family, with_barrel_wall

NAME = "hoop"
TITLE = "Barrel as a ring or a shell: BBCOR, hit speed and (2,1) frequency vs barrel wall"
TAKES = frozenset({"--pitch-speed", "--swing-speed", "--location", "--walls", "--mesh"})
MODELS = ("ring", "shell")
BBCOR_PITCH_M_S = 60.8  # ASTM F2219 / NCAA: 136 mph onto the stationary bat
BBCOR_LOCATIONS_MM = (640.0, 680.0, 720.0, 760.0)
MEASURED_HZ = (1000.0, 3000.0)  # hollow bats' (2,1) hoop modes (Russell 2017; 1-3 kHz accepted)
TAPERED = "aluminum-tapered"


def _family(s_walls: tuple[float, ...]) -> dict[str, Bat]:
    """The bats of the study by label: aluminum at each wall, and aluminum-tapered."""
    bats = {f"aluminum t={t:g}": b for t, b in wall_family(load_bat("aluminum"), s_walls).items()}
    tapered = load_bat(TAPERED)
    wall = max(tapered.wall_t_m) * 1e3
    bats[f"{TAPERED} t={wall:.2f}"] = with_barrel_wall(tapered, wall, wall)
    return bats


def run(ctx: StudyContext) -> StudyOutput:
    """BBCOR, hit speed and (2,1) frequency per bat and barrel model."""
    s = ctx.settings
    mlb, traditional = load_ball("mlb"), load_ball("traditional")
    bats = _family(s.walls_mm)
    runs = [(label, model, dataclasses.replace(bat, barrel_model=model))
            for label, bat in bats.items() for model in MODELS]
    points = []
    for _, _, bat in runs:
        points += [ImpactPoint(bat, mlb, x * 1e-3, 0.0, BBCOR_PITCH_M_S, s.mesh)
                   for x in BBCOR_LOCATIONS_MM]
        points.append(ImpactPoint(bat, traditional, s.location_mm * 1e-3, s.swing_speed_m_s,
                                  s.pitch_speed_m_s, s.mesh))
    outcomes = ctx.runner.run(points, ctx.progress)
    per = len(BBCOR_LOCATIONS_MM) + 1
    rows, table = [], {}
    for i, (label, model, bat) in enumerate(runs):
        got = outcomes[i * per:(i + 1) * per]
        cors = [o["cor"] for o in got[:-1]]
        best = int(np.argmax(cors))
        row = {"bat": label, "barrel_model": model, "wall_mm": max(bat.wall_t_m) * 1e3,
               "bbcor": cors[best], "bbcor_at_mm": BBCOR_LOCATIONS_MM[best],
               "hit_speed_mps": got[-1]["hit_speed_mps"], "freq21_hz": got[-1]["hoop_freq_hz"],
               "bat_vibration_J": got[-1]["energy_bat_vibration_J"]}
        rows.append(row)
        table.setdefault(label, {})[model] = row
    checks = [_frequency_check(table), _bbcor_check(table)]
    return StudyOutput(
        name=NAME, title=TITLE,
        conditions={"bats": list(bats), "bbcor_ball": mlb.name,
                    "bbcor_pitch_mps": BBCOR_PITCH_M_S,
                    "bbcor_locations_mm": list(BBCOR_LOCATIONS_MM),
                    "hit_ball": traditional.name, "location_mm": s.location_mm,
                    "swing_speed_mps": s.swing_speed_m_s, "pitch_speed_mps": s.pitch_speed_m_s,
                    "walls_mm": list(s.walls_mm), "mesh": s.mesh},
        rows=rows, derived={"bats": table}, checks=checks, notes=[_note(table, s.location_mm)],
        figure=functools.partial(_figure, table))


def _frequency_check(table: dict) -> Check:
    """The shell's (2,1) frequency of every bat inside the measured band."""
    lo, hi = MEASURED_HZ
    f = {label: m["shell"]["freq21_hz"] for label, m in table.items()}
    ring = {label: m["ring"]["freq21_hz"] for label, m in table.items()}
    return Check(
        "barrel (2,1) frequency, shell model, inside the 1-3 kHz measured on hollow bats",
        "1000-2500 Hz, ping at 2200 Hz (Russell 2017)",
        ", ".join(f"{k}: {v:.0f}" for k, v in f.items()) + " Hz",
        "ring: " + ", ".join(f"{v:.0f}" for v in ring.values()) + " Hz",
        all(lo <= v <= hi for v in f.values()))


def _bbcor_check(table: dict) -> Check:
    """A thicker wall stiffens the barrel: BBCOR falls with the wall, for both models."""
    alu = [m for label, m in table.items() if label.startswith("aluminum t=")]
    falls = {model: [m[model]["bbcor"] for m in alu] for model in MODELS}
    ok = all(bool(np.all(np.diff(v) < 0)) for v in falls.values()) if len(alu) > 1 else None
    return Check("BBCOR falls as the barrel wall grows (aluminum, each model)", "—",
                 "; ".join(f"{model}: " + " → ".join(f"{v:.3f}" for v in vals)
                           for model, vals in falls.items()), "—", ok)


def _note(table: dict, location_mm: float) -> str:
    parts = []
    for label, m in table.items():
        r, s = m["ring"], m["shell"]
        parts.append(f"{label} mm: (2,1) {r['freq21_hz']:.0f} → {s['freq21_hz']:.0f} Hz, "
                     f"BBCOR {r['bbcor']:.3f} → {s['bbcor']:.3f}, hit speed at "
                     f"{location_mm:g} mm {r['hit_speed_mps']:.2f} → {s['hit_speed_mps']:.2f} m/s")
    return ("Ring → shell. " + "; ".join(parts) + ". The shell's (2,1) mode is stiffer than "
            "the ring's (Flügge's axial membrane term for a barrel 2.5-4.5 diameters long) and "
            "takes only part of the barrel's compliance at the patch; the higher shell modes "
            "(n = 2-4, m = 2-5) add back less than the ring's softness gave, so the shell "
            "barrel returns less: the ring overstated the trampoline.")


def _figure(table: dict):
    fig, (ax, fax) = plots.new_figure(2, height=6.0)
    alu = {label: m for label, m in table.items() if label.startswith("aluminum t=")}
    walls = [m["ring"]["wall_mm"] for m in alu.values()]
    for model, style in (("ring", "o--"), ("shell", "o-")):
        ax.plot(walls, [m[model]["bbcor"] for m in alu.values()], style, ms=4,
                label=f"aluminum, {model}")
        fax.plot(walls, [m[model]["freq21_hz"] for m in alu.values()], style, ms=4,
                 label=f"aluminum, {model}")
    for label, m in table.items():
        if label not in alu:
            for model, mark in (("ring", "s"), ("shell", "D")):
                ax.plot([m[model]["wall_mm"]], [m[model]["bbcor"]], mark, ms=7,
                        label=f"{TAPERED}, {model}")
                fax.plot([m[model]["wall_mm"]], [m[model]["freq21_hz"]], mark, ms=7,
                         label=f"{TAPERED}, {model}")
    ax.axhline(0.5, color="grey", linestyle="--", linewidth=0.8)
    ax.set_ylabel("BBCOR (stationary bat, 60.8 m/s)")
    ax.legend(fontsize="small")
    fax.axhspan(*MEASURED_HZ, color="0.9")
    fax.set_ylabel("(2,1) frequency (Hz)")
    fax.set_xlabel("barrel wall (mm)")
    fax.legend(fontsize="small")
    return fig
