"""The emulated machine for a user's own controller, on a lockstep CAN bus the test steps.

Stepping contract: the test owns the clock. Each `step()` is one 1 ms step of the
machine, in this order: (1) the machine takes the command frames the controller sent
since the last step (they act at the time they were sent, or at their ActTime_us);
(2) the plant and devices advance 1 ms (20 us sub-steps inside), the solver runs if the
ball met the bat; (3) the field frames due by then go out on the bus, stamped in session
seconds (`msg.timestamp`); (4) every scan registered with `on_scan` runs once with the new
session time (ns). One thread, no wall clock: the same seed and the same controller give
the same frames, run after run. A controller that is not registered runs whenever the test
calls it between steps; it sees only CAN frames (plc/batrig.dbc), never the machine.
"""

from __future__ import annotations

import math
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can
from cantools.database.can import Database

from plc.fieldbus import database, dbc_path
from solver.ball import Ball
from solver.bat import Bat

from ..config.machine import MachineConfig
from ..plant import drive_kernel as dk
from ..plant.impact import Hit
from .faults import Fault, FaultInjector, parse_fault
from .rig import Rig
from .step import MachineStep

STEP_NS = 1_000_000


@dataclass(frozen=True)
class Truth:
    """The machine's own state at one instant, beside what its bus says.

    Angles from home, positions in the world frame of machine/plant/flight.py: origin on the
    pivot axis, X along the bat at the impact angle, Y toward the pitcher, Z up (m).
    """

    t_s: float
    bat_angle_deg: float
    bat_speed_rad_s: float
    swing_speed_mps: float  # at the swing point, 150 mm from the barrel end
    ball: str  # "pitch" (in flight toward the bat), "hit" (flying off it) or "" (none)
    ball_position_m: tuple[float, float, float] | None
    ball_speed_mps: float | None
    wheel_rpm: tuple[float, float]
    positioner_mm: float  # the pitcher's aim, mm from the knob
    balls_left: int  # in the feed's magazine


@dataclass(frozen=True)
class Impact:
    """Where and how the ball met the bat, and the solver's hit speed (None: no solution)."""

    t_s: float
    location_mm: float  # from the knob
    bat_angle_deg: float
    swing_speed_mps: float
    pitch_speed_mps: float
    hit_speed_mps: float | None


def impact_of(hit: Hit, impact_rad: float) -> Impact:
    """The Impact record of a session Hit."""
    c = hit.contact
    return Impact(c.t_ns * 1e-9, c.location_m * 1e3, math.degrees(impact_rad + c.phi_rad),
                  hit.swing_speed_m_s, hit.pitch_speed_m_s,
                  None if hit.result is None else float(hit.result.hit_speed_m_s))


class LockstepMachine:
    """The emulated machine on its own lockstep channel; `bus` is the controller's.

    A context manager: leaving it shuts every bus it opened down.
    """

    def __init__(self, machine: MachineConfig, bat: Bat, ball: Ball, seed: int = 0,
                 faults: list[Fault | str] | None = None, mesh: str = "coarse",
                 reload_feed: bool = True) -> None:
        self.config, self.bat_model, self.ball_model = machine, bat, ball
        self.rig = Rig(machine, bat, seed)
        self.db: Database = database()
        self.dbc_path: Path = dbc_path()
        self._faults: list[Fault] = []
        self.injector = FaultInjector(self._faults, seed)
        for f in faults or ():
            self.inject(f)
        self._step = MachineStep(self.rig, self.injector, ball, mesh, machine.impact_rad)
        # The operator refills an empty magazine, as under `batrig machine run`; off, the
        # controller meets the empty feed (FeedStatus.BallReady = 0).
        self.reload_feed = reload_feed
        self.channel = f"batrig-{uuid.uuid4()}"
        self._buses: list[can.BusABC] = []
        self._field = self.open_bus(receive=False)  # the devices only send on it
        command_ids = [m.frame_id for m in self.db.messages if m.senders[0] == "PLC"]
        # The machine hears only what a controller may command: the devices' own frames are
        # not queued for it (an exact-id acceptance filter, as a CAN controller's).
        self._tap = self.open_bus(can_filters=[
            {"can_id": i, "can_mask": 0x7FF, "extended": False} for i in command_ids])
        self.bus: can.BusABC = self.open_bus()
        self._scans: list[Callable[[int], None]] = []
        self._last: dict[int, can.Message] = {}
        self._seen: dict[int, int] = {}
        self.impacts: list[Impact] = []
        self.commands_taken = 0
        self.max_angle_deg = math.degrees(self.rig.plant.drive.angle_rad)
        self.t_ns = 0

    # ------------------------------------------------------------------ buses
    def open_bus(self, **options: Any) -> can.BusABC:
        """Another connection to the machine's channel (a second node, a bus monitor)."""
        b = can.Bus(interface="lockstep", channel=self.channel, **options)
        self._buses.append(b)
        return b

    def on_scan(self, scan: Callable[[int], None]) -> None:
        """Run scan(t_ns) after every step, as the controller's scan cycle."""
        self._scans.append(scan)

    # --------------------------------------------------------------- stepping
    def step(self, n: int = 1) -> None:
        """Advance n steps of 1 ms (see the module's stepping contract)."""
        rig, step, seen, last = self.rig, self._step, self._seen, self._last
        for _ in range(n):
            t0 = self.t_ns
            while (msg := self._tap.recv(timeout=0.0)) is not None:
                fid = msg.arbitration_id
                last[fid] = msg
                seen[fid] = seen.get(fid, 0) + 1
                self.commands_taken += int(step.command(msg, t0))
            feed = rig.feed
            if self.reload_feed and feed is not None and feed.balls == 0 and feed.capacity > 0:
                feed.load()
            t = t0 + STEP_NS
            hit = step.advance(t)
            if hit is not None:
                self.impacts.append(impact_of(hit, self.config.impact_rad))
            chunk = rig.last_chunk
            if chunk is not None and chunk.drive.t_ns.size:
                peak = math.degrees(float(chunk.drive.col(dk.C_TH).max()))
                self.max_angle_deg = max(self.max_angle_deg, peak)
            for msg in step.frames(t):
                self._field.send(msg)
                fid = msg.arbitration_id
                last[fid] = msg
                seen[fid] = seen.get(fid, 0) + 1
            self.t_ns = t
            for scan in self._scans:
                scan(t)

    def advance(self, ms: float) -> None:
        """Step for ms milliseconds of session time (whole steps, rounded up)."""
        if ms < 0:
            raise ValueError(f"advance: ms = {ms:g} must be >= 0")
        self.step(math.ceil(ms - 1e-9))

    def run_until(self, predicate: Callable[[], bool], timeout_ms: float) -> bool:
        """Step until predicate() holds (checked after each step's scans) or timeout_ms of
        session time have passed; True if it held."""
        end = self.t_ns + round(timeout_ms * 1e6)
        while self.t_ns < end:
            self.step()
            if predicate():
                return True
        return False

    # ----------------------------------------------------------- what the bus said
    def last(self, name: str) -> dict[str, Any] | None:
        """The latest frame of that DBC name on the bus (from the field or the controller),
        decoded to physical values; None if none was seen."""
        spec = self.db.get_message_by_name(name)
        msg = self._last.get(spec.frame_id)
        if msg is None:
            return None
        return spec.decode(bytes(msg.data), decode_choices=False)

    def seen(self, name: str) -> int:
        """How many frames of that DBC name went over the bus so far."""
        return self._seen.get(self.db.get_message_by_name(name).frame_id, 0)

    # ----------------------------------------------------------------- truth
    @property
    def t_s(self) -> float:
        """Session time now (s)."""
        return self.t_ns * 1e-9

    @property
    def truth(self) -> Truth:
        """The machine's state now, from the plant itself (not from its sensors)."""
        plant = self.rig.plant
        drive = plant.drive
        kind, pos, speed = "", None, None
        for f in reversed(plant.flights):
            tr = f.trajectory
            if tr.t0_ns <= plant.t_ns <= min(f.until_ns, tr.end_ns):
                s = tr.at(plant.t_ns)
                kind, pos = f.kind, (float(s[0]), float(s[1]), float(s[2]))
                speed = math.sqrt(float(s[3] ** 2 + s[4] ** 2 + s[5] ** 2))
                break
        feed = self.rig.feed
        return Truth(plant.t_ns * 1e-9, math.degrees(drive.angle_rad), drive.omega_rad_s,
                     drive.swing_speed_mps, kind, pos, speed, plant.pitcher.rpm,
                     plant.positioner.position_m * 1e3, 0 if feed is None else feed.balls)

    @property
    def impact(self) -> Impact | None:
        """The latest impact, or None before the ball has met the bat."""
        return self.impacts[-1] if self.impacts else None

    @property
    def hard_stop_deg(self) -> float:
        """Where the drive's hard stop is (deg from home)."""
        return math.degrees(self.config.drive.stop_rad)

    @property
    def impact_deg(self) -> float:
        """The bat angle at which the machine is built to meet the ball (deg from home)."""
        return math.degrees(self.config.impact_rad)

    @property
    def commands_refused(self) -> int:
        """Command frames the devices refused (short payload, value outside the DBC)."""
        return self.rig.rejected

    # ----------------------------------------------------------------- faults
    def inject(self, fault: Fault | str) -> Fault:
        """Add a fault, in `batrig session --fault` syntax (times are session seconds)."""
        f = parse_fault(fault) if isinstance(fault, str) else fault
        self._faults.append(f)
        return f

    @property
    def notes(self) -> list[tuple[int, str]]:
        """(t_ns, text) of each fault as it started and cleared."""
        return list(self.injector.notes)

    # ---------------------------------------------------------------- closing
    def close(self) -> None:
        """Shut every bus down (idempotent)."""
        for b in self._buses:
            b.shutdown()
        self._buses.clear()

    def __enter__(self) -> LockstepMachine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
