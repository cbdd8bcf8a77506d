"""The machine's physics on one integer-ns clock: drive, pitcher, flight, aim, impact."""

from typing import TYPE_CHECKING

from machine import lazy_face

if TYPE_CHECKING:
    from .drive import Drive
    from .flight import Trajectory, fly
    from .impact import Hit, find_contact, resolve_hit
    from .pitcher import Pitcher
    from .plant import Plant, PlantChunk
    from .positioner import Positioner
    from .swing import SwingResult, run_swing

_NAMES = {
    "Drive": "drive",
    "Hit": "impact",
    "Pitcher": "pitcher",
    "Plant": "plant",
    "PlantChunk": "plant",
    "Positioner": "positioner",
    "SwingResult": "swing",
    "Trajectory": "flight",
    "find_contact": "impact",
    "fly": "flight",
    "resolve_hit": "impact",
    "run_swing": "swing",
}
__all__ = [
    "Drive",
    "Hit",
    "Pitcher",
    "Plant",
    "PlantChunk",
    "Positioner",
    "SwingResult",
    "Trajectory",
    "find_contact",
    "fly",
    "resolve_hit",
    "run_swing",
]
__getattr__, __dir__ = lazy_face(__name__, _NAMES)
