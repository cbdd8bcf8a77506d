"""One step of the emulated machine as its bus sees it: faults, plant, impact, frames.

A lockstep session (machine/session/session.py) and the real-time machine on a bus
(machine/session/realtime.py) step the same way; only what they do with the frames differs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import can

from solver.ball import Ball

from ..plant.impact import Hit, find_contact, resolve_hit
from ..plant.impactprovider import ImpactProvider
from .faults import FaultInjector
from .rig import Rig


@dataclass
class MachineStep:
    """The rig with its injected faults, the ball it is fed and the solver's mesh; `impact`
    answers the contacts (None: the direct solver on `mesh`)."""

    rig: Rig
    faults: FaultInjector
    ball: Ball
    mesh: str
    impact_rad: float
    solver_s: float = 0.0  # wall time in contact search and solver so far (s)
    impact: ImpactProvider | None = None

    def advance(self, t_ns: int) -> Hit | None:
        """Advance to t_ns: plant faults, plant and devices, then the impact if the ball met
        the bat (its result fed back into the plant)."""
        self.faults.plant(self.rig, t_ns)
        chunk = self.rig.step_to(t_ns)
        w0 = time.perf_counter()
        hit = None
        contact = find_contact(self.rig.plant, chunk, self.impact_rad)
        if contact is not None:
            hit = resolve_hit(self.rig.plant, contact, self.ball, self.mesh, self.impact)
        self.solver_s += time.perf_counter() - w0
        return hit

    def frames(self, t_ns: int) -> list[can.Message]:
        """The field's frames due by t_ns, as the (faulty) bus delivers them."""
        frames = self.rig.poll(t_ns)
        if self.faults.faults:
            frames = self.faults.frames(frames, t_ns)
        return frames

    def command(self, msg: can.Message, t_ns: int) -> bool:
        """Hand a PLC command to its device unless a fault keeps it away; True if taken."""
        return self.faults.command_passes(msg, t_ns) and self.rig.handle(msg)
