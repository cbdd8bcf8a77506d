"""The studies' grids: locations on the hitting surface, wall thicknesses.

The syntax (`START:STOP:STEP` or `a,b,c`) is machine/config/grid.py's, shared by every command.
Locations are mm from the knob (docs/design.md §4); wall thicknesses are mm.
"""

from __future__ import annotations

from solver.errors import ModelError

from ..config import grid
from .errors import StudyError

# The solver's hitting surface: the grips end at 250 mm, the catalogue bats at 860 mm.
HITTING_SURFACE_MM = (250.0, 860.0)


def parse_grid(text: str, option: str) -> tuple[float, ...]:
    """machine.config.grid.parse_grid, its error as the studies' StudyError."""
    try:
        return grid.parse_grid(text, option)
    except ModelError as exc:
        raise StudyError(str(exc)) from None


def parse_locations(text: str, option: str = "--locations") -> tuple[float, ...]:
    """Impact locations (mm from the knob), sorted, each on the hitting surface."""
    values = tuple(sorted(parse_grid(text, option)))
    lo, hi = HITTING_SURFACE_MM
    bad = [v for v in values if not lo <= v < hi]
    if bad:
        raise StudyError(
            f"{option}: {bad[0]:g} mm is off the hitting surface: use {lo:g} to {hi:g} mm from "
            f"the knob (the grips end at {lo:g} mm, the barrel at {hi:g} mm)"
        )
    return values


def parse_walls(text: str, option: str = "--walls") -> tuple[float, ...]:
    """Barrel wall thicknesses (mm), sorted, each > 0 (the bat checks the upper bound)."""
    values = tuple(sorted(parse_grid(text, option)))
    if values[0] <= 0:
        raise StudyError(f"{option}: a wall of {values[0]:g} mm is not allowed: use walls > 0 mm")
    return values
