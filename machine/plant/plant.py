"""The whole emulated machine's physics on one integer-ns clock: drive, pitcher, ball, aim.

`advance_to` steps every part to the same grid time and returns what happened, for the
field devices to observe. The impact itself is out of scope here: `apply_impact` is the
hook through which a session feeds the FE solver's result back (a reaction torque history
on the bat shaft and the hit ball's velocity).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np

from solver.bat import Bat
from solver.batmodal import swing_omega
from solver.errors import ModelError
from solver.inertia import mass_properties

from ..config.devices import CurtainSpec, GateSpec
from ..config.machine import MachineConfig
from ..config.pitch import RPM
from . import drive_kernel as dk
from . import pitcher_kernel as pk
from .drive import Drive, DriveChunk
from .flight import Trajectory, fly
from .pitcher import Pitcher, PitcherChunk
from .plant_kernel import advance_quiet
from .positioner import Positioner

# Quiet advances whose traces one block of three arrays holds (Plant._trace_room): three
# allocations for 16 advances, not for each. 16 of the session's 1 ms advances (50 sub-steps,
# 176 B each) are ~140 kB in all, each array under glibc's 128 KiB threshold for mapping fresh
# pages (the drive's rows, the largest, 94 KiB).
TRACE_ROOM_ADVANCES = 16
# Only advances of up to this many sub-steps share a block; a longer one gets arrays of its
# own, exactly its size (its kernel's work, ~0.4 us a sub-step, > 25 us, dwarfs the ~1 us
# the three allocations cost). So a chunk keeps at most 16 x 64 rows alive (~180 kB, the
# drive's rows 120 KiB: still under that threshold), not a slice of a long advance's block.
TRACE_ROOM_MAX_STEPS = 64

_T = TypeVar("_T")
_new = object.__new__


def frozen(cls: type[_T], **fields: Any) -> _T:
    """cls(**fields) of a frozen dataclass, every field given (none computed after): the
    fields put in its __dict__ at once, as its __init__ leaves them, without the
    object.__setattr__ a field its generated __init__ calls (~1 us for two fields: the
    plant makes three such chunks a millisecond)."""
    obj = _new(cls)
    obj.__dict__.update(fields)
    return obj


@dataclass
class Flight:
    """One ball flight segment; `until_ns` cuts it where the bat hit the ball."""

    trajectory: Trajectory
    kind: str  # "pitch" or "hit"
    until_ns: float = math.inf


@dataclass(frozen=True)
class PlantChunk:
    """What one advance produced: the drive's and the pitcher's traces over (t0, t1].

    new_flights: the flights begun since the last advance, in order: balls that left the
    wheels in this chunk, then hit balls the impact hook started before it.
    """

    t0_ns: int
    t1_ns: int
    drive: DriveChunk
    pitcher: PitcherChunk
    new_flights: tuple[Flight, ...] = field(default=())


class Plant:
    """Drive + pitcher + positioner + ball flights + safety inputs."""

    def __init__(
        self,
        machine: MachineConfig,
        bat: Bat,
        rng: np.random.Generator,
        pressure_pa_g: float = 0.0,
        rpm: tuple[float, float] = (0.0, 0.0),
        location_m: float | None = None,
        dt_ns: int = 20_000,
    ) -> None:
        self.machine = machine
        self.bat = bat
        props = mass_properties(bat)
        self.bat_inertia_kgm2 = props.moi_pivot_kgm2
        self.swing_radius_m = 1.0 / swing_omega(bat, 1.0)
        self.drive = Drive(machine.drive, props.moi_pivot_kgm2, self.swing_radius_m,
                           pressure_pa_g, dt_ns)
        self.pitcher = Pitcher(machine.pitcher, machine.flight, rng, rpm, dt_ns)
        self.positioner = Positioner(machine.positioner, location_m)
        self._stroke_m = machine.drive.cylinder.stroke_m
        self.t_ns = 0
        self.dt_ns = dt_ns
        self.flights: list[Flight] = []  # the ball in the air and the last shot's flights
        self._hit_flights: list[Flight] = []  # begun by apply_impact since the last advance
        self.guard_closed = True
        self.estop_ok = True
        self._exits_seen = 0
        # A hit ball is seen only where it crosses a gate's beam edges or the curtain's
        # plane: its flight is integrated until it can cross none of them any more (a
        # 20 m flight took ~1 ms of the real-time step at the impact).
        r = machine.flight.radius_m
        planes = [p for d in machine.devices if isinstance(d, GateSpec)
                  for p in (d.distance_m - r, d.distance_m + r)]
        planes += [d.distance_m for d in machine.devices if isinstance(d, CurtainSpec)]
        self._watched = (min(planes), max(planes)) if planes else None
        self._room = (np.empty(0, np.int64), np.empty((0, dk.N_TRACE)),
                      np.empty((0, pk.N_TRACE)))  # times, drive and wheel rows
        self._room_at = 0  # the first row of the room not handed out

    @property
    def safety_ok(self) -> bool:
        """True while the safety chain (guard door closed, e-stop released) is made."""
        return self.guard_closed and self.estop_ok

    def set_safety(self, guard_closed: bool | None = None, estop_ok: bool | None = None) -> None:
        """Open or close the guard door, press or release the e-stop.

        The chain is hard-wired, as on a real machine, not left to the PLC: opening it cuts
        the valve's solenoids (the spool springs to centre), the wheel drives' torque (they
        coast down) and the feed. Closing it again restarts nothing.
        """
        if guard_closed is not None:
            self.guard_closed = guard_closed
        if estop_ok is not None:
            self.estop_ok = estop_ok
        if not self.safety_ok:
            self.drive.cancel_valve_events()
            self.drive.command_valve("centre", self.t_ns)
            self.pitcher.set_rpm(*(w / RPM for w in self.pitcher.w_set), enable=False)

    @property
    def pivot_m(self) -> float:
        """Pivot position (m from the knob)."""
        return self.bat.pivot_m

    def contact_y_m(self, location_m: float) -> float:
        """Ball-centre distance from the bat axis at contact (m): bat radius + ball radius."""
        d = float(self.bat.diameter(np.array([location_m]))[0])
        return 0.5 * d + self.machine.flight.radius_m

    def advance_to(self, t_ns: int) -> PlantChunk:
        """Advance every part to the last grid time <= t_ns."""
        t0 = self.t_ns
        n = max(0, (t_ns - t0) // self.dt_ns)
        t1 = t0 + n * self.dt_ns
        if n and self.drive.quiet and self.pitcher.quiet:
            drive, pitch = self._advance_quiet(n)
        else:
            drive = self.drive.advance_to(t1)
            pitch = self.pitcher.advance_to(t1)
        self.positioner.advance_to(t1)
        new = []
        fresh = self.pitcher.exit_count - self._exits_seen  # balls out in this chunk
        for ex in list(self.pitcher.exits)[-fresh:] if fresh else ():
            aim = self.positioner.position_m - self.pivot_m
            f = Flight(self.pitcher.launch(ex, aim), "pitch")
            # A new pitch starts a new shot: the flights over by now are not kept (none of
            # them could be hit any more: see apply_impact).
            t0_ns = f.trajectory.t0_ns
            self.flights = [g for g in self.flights
                            if g.until_ns > t0_ns and g.trajectory.end_ns >= t0_ns]
            self.flights.append(f)
            new.append(f)
        self._exits_seen = self.pitcher.exit_count
        if self._hit_flights:
            new += self._hit_flights
            self._hit_flights = []
        self.t_ns = t1
        return frozen(PlantChunk, t0_ns=t0, t1_ns=t1, drive=drive, pitcher=pitch,
                      new_flights=tuple(new))

    def _advance_quiet(self, n: int) -> tuple[DriveChunk, PitcherChunk]:
        """Drive.advance_to and Pitcher.advance_to of n sub-steps when both are quiet, in one
        kernel call (plant_kernel.advance_quiet: the same kernels on the same arrays)."""
        d, w, dt_ns = self.drive, self.pitcher, self.dt_ns
        onto, contact = d.stop_scratch(n), d._contact
        w1, w2 = w.w_set
        times, rows, wrows = self._trace_room(n)
        d.spool, n_far, n_home, far, home = advance_quiet(
            d.y, d.p, d._dt_s, d.spool, d.target, d._rate, d.p_set, self._stroke_m,
            contact["far"], contact["home"], onto, w.y, w.p, w1, w2, w.enable, self.t_ns,
            dt_ns, times, rows, wrows)
        if far is not contact["far"] or home is not contact["home"]:
            contact["far"], contact["home"] = far, home
        d.t_ns += n * dt_ns
        w.t_ns += n * dt_ns
        drive = frozen(DriveChunk, t_ns=times, rows=rows)  # both share the times, as the parts'
        if n_far + n_home:
            d.stop_faults(drive, onto, n_far, n_home)
        return drive, frozen(PitcherChunk, t_ns=times, rows=wrows)

    def _trace_room(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Arrays for the times and traces of an advance of n sub-steps, never handed out
        before: for n up to TRACE_ROOM_MAX_STEPS the next rows of blocks made for
        TRACE_ROOM_ADVANCES such advances at a time (a chunk's arrays keep their block alive
        while the chunk lives; no chunk's change), else arrays of exactly n rows."""
        if n > TRACE_ROOM_MAX_STEPS:
            return np.empty(n, np.int64), np.empty((n, dk.N_TRACE)), np.empty((n, pk.N_TRACE))
        at = self._room_at
        times, rows, wrows = self._room
        if at + n > times.shape[0]:
            size = TRACE_ROOM_ADVANCES * n
            times, rows, wrows = self._room = (np.empty(size, np.int64),
                                               np.empty((size, dk.N_TRACE)),
                                               np.empty((size, pk.N_TRACE)))
            at = 0
        self._room_at = at + n
        return times[at:at + n], rows[at:at + n], wrows[at:at + n]

    def apply_impact(self, t_ns: int, dt_ns: int, torque_nm: np.ndarray,
                     hit_velocity_mps: np.ndarray | None) -> Flight | None:
        """Feed an impact back: reaction torque history on the bat from t_ns (N m, + along the
        swing, one sample per dt_ns) and the hit ball's velocity (m/s, world frame).

        The pitched ball's flight is cut at t_ns; the hit ball flies on from where it was.
        """
        self.drive.apply_torque(t_ns, dt_ns, torque_nm)
        if hit_velocity_mps is None:
            return None
        live = [f for f in self.flights if f.trajectory.t0_ns <= t_ns <= f.trajectory.end_ns
                and t_ns < f.until_ns]
        if not live:
            raise ModelError(f"no ball in flight at t = {t_ns} ns to hit")
        src = live[-1]
        src.until_ns = t_ns
        pos = src.trajectory.at(t_ns)[:3]
        traj = fly(t_ns, pos, np.asarray(hit_velocity_mps, float), self.machine.flight.drag_k,
                   self.machine.flight.step_s, watch=self._watched)
        hit = Flight(traj, "hit")
        self.flights.append(hit)
        self._hit_flights.append(hit)
        return hit
