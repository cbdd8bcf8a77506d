"""Who answers the impact in the machine's step: the FE solver itself, or its surface.

`impact_solver("direct" | "surface", ...)` makes the provider a MachineStep takes. The
surface answers in microseconds inside its domain and hands anything outside it to the
direct solver, counting those fallbacks (a real-time loop stalls on each of them).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from solver.ball import Ball
from solver.bat import Bat
from solver.batimpact import BatImpact, bat_impact
from solver.errors import ModelError

from ..studies.cache import canonical
from .impactsurface import ImpactSurface, load_surface

KINDS = ("direct", "surface")


class ImpactProvider(Protocol):
    """solve() gives bat_impact's answer for one contact; fallbacks counts direct solves
    a fast provider could not avoid."""

    kind: str
    fallbacks: int

    def solve(self, bat: Bat, location_m: float, swing_m_s: float,
              pitch_m_s: float) -> BatImpact:
        """The impact at location_m (m from the knob), swing and pitch speeds (m/s)."""


@dataclass
class DirectImpact:
    """The FE solver on every contact (35-90 ms on the coarse mesh)."""

    ball: Ball
    mesh: str
    kind: str = "direct"
    fallbacks: int = 0

    def solve(self, bat: Bat, location_m: float, swing_m_s: float,
              pitch_m_s: float) -> BatImpact:
        """bat_impact on this contact."""
        return bat_impact(bat, self.ball, location_m, swing_m_s, pitch_m_s, mesh=self.mesh)


@dataclass
class SurfaceImpact:
    """The surface inside its domain (and for its own bat), the direct solver elsewhere."""

    surface: ImpactSurface
    direct: DirectImpact
    kind: str = "surface"
    fallbacks: int = 0
    answered: int = 0  # contacts the surface answered
    _seen: dict[int, tuple[Bat, bool]] = field(default_factory=dict, repr=False)

    def solve(self, bat: Bat, location_m: float, swing_m_s: float,
              pitch_m_s: float) -> BatImpact:
        """The surface's answer, or the direct solve (counted) outside its domain."""
        result = None
        if self._is_surface_bat(bat):
            result = self.surface.impact(location_m, swing_m_s, pitch_m_s)
        if result is None:
            self.fallbacks += 1
            return self.direct.solve(bat, location_m, swing_m_s, pitch_m_s)
        self.answered += 1
        return result

    def _is_surface_bat(self, bat: Bat) -> bool:
        """True if bat is the surface's (by identity, else by its canonical fields once)."""
        own = self.surface.spec.bat
        if bat is own:
            return True
        seen = self._seen.get(id(bat))
        if seen is None or seen[0] is not bat:  # kept with the bat: an id may be reused
            seen = self._seen[id(bat)] = (bat, canonical(bat) == canonical(own))
        return seen[1]


def impact_solver(kind: str, bat: Bat, ball: Ball, mesh: str,
                  cache_dir: Path | str | None = None, progress: bool = False,
                  workers: int | None = None) -> DirectImpact | SurfaceImpact:
    """The impact provider of this kind for bat x ball x mesh; a surface comes from the
    cache (cache_dir, else $BATRIG_SURFACE_CACHE, else the user's cache) or is built there."""
    direct = DirectImpact(ball, mesh)
    if kind == "direct":
        return direct
    if kind == "surface":
        return SurfaceImpact(load_surface(bat, ball, mesh, cache_dir, workers, progress), direct)
    raise ModelError(f"impact provider {kind!r} is not known: use one of {', '.join(KINDS)}")
