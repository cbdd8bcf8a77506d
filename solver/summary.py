"""A bat's static figures in the units of the CLI and the paper (mm, g, Hz)."""

from __future__ import annotations

from typing import Any

from .bat import Bat
from .beam import assemble, bending_frequencies, node_positions
from .bend import three_point_bend
from .blas import single_threaded
from .catalogue import DATA
from .fields import read_toml
from .inertia import mass_properties


def paper_values() -> dict[str, Any]:
    """The paper's tables that batrig reproduces (solver/data/paper.toml)."""
    return read_toml(DATA / "paper.toml")


@single_threaded
def bat_summary(bat: Bat, n_modes: int = 3) -> dict[str, Any]:
    """Mass properties, pendulum period, COP and bending frequencies of a bat."""
    mp = mass_properties(bat)
    beam = assemble(bat, node_positions(bat))
    return {
        "name": bat.name,
        "description": bat.description,
        "length_mm": bat.length_m * 1e3,
        "mass_g": mp.mass_kg * 1e3,
        "cg_mm": mp.cg_m * 1e3,
        "pivot_mm": bat.pivot_m * 1e3,
        "moi_pivot_kgm2": mp.moi_pivot_kgm2,
        "moi_cg_kgm2": mp.moi_cg_kgm2,
        "pendulum_period_s": mp.pendulum_period_s,
        "cop_mm": mp.cop_m * 1e3,
        "modes_hz": [float(f) for f in bending_frequencies(beam, None, n_modes)],
        "modes_pinned_hz": [float(f) for f in bending_frequencies(beam, bat.pivot_m, n_modes)],
    }


def bend_summary(bat: Bat) -> dict[str, Any]:
    """Table 5's three-point bend: deflection (mm), continuous and, if sleeved, discrete."""
    cont = three_point_bend(bat)
    out: dict[str, Any] = {
        "name": bat.name,
        "displacement_mm": cont.deflection_m * 1e3,
        "bending_mm": cont.bending_m * 1e3,
        "shear_mm": cont.shear_m * 1e3,
        "load_N": cont.load_N,
        "load_at_mm": cont.load_at_m * 1e3,
        "supports_mm": [s * 1e3 for s in cont.supports_m],
    }
    if bat.sleeves:
        out["displacement_discrete_mm"] = three_point_bend(bat, discrete=True).deflection_m * 1e3
    return out
