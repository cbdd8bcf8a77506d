"""An emulated test session: plant, field devices, PLC and host on one clock over CAN.

Each 1 ms step: the plant advances (its own 20 us sub-steps inside); when the ball meets
the bat the solver computes the impact and the plant takes its reaction and the hit
ball; every device's frames go out on its node's bus; the PLC scans; the host reads the
PLC's frames; the PLC's commands reach the devices. All buses are python-can buses on
one in-process channel (interface `lockstep` by default, `virtual` also works), so the
PLC sees exactly what it would see on a real adapter.
"""

from __future__ import annotations

import bisect
import gc
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from operator import itemgetter
from typing import Any

import can

from plc.config import PlcConfig
from plc.events import Kind
from plc.fieldbus import database
from plc.runtime import ScanRuntime
from plc.sequence import Limits, ShotSequence
from plc.states import Command, Mode, State
from solver.ball import Ball
from solver.bat import Bat

from ..config.machine import MachineConfig
from ..devices.actuators import FeedNode
from ..plant.impact import Hit
from ..plant.impactprovider import ImpactProvider
from ..rig.faults import Fault, FaultInjector
from ..rig.rig import Rig
from ..rig.step import MachineStep

SCAN_NS = 1_000_000
SHOT_TIMEOUT_NS = 30_000_000_000  # wheels from rest take ~5 s; a shot never needs 30
GEN0_OBJECTS = 10_000  # the collector's young generation during a session (see __enter__)


@dataclass(frozen=True)
class ShotPlan:
    """One requested shot: aim (mm from the knob), swing and pitch speeds (m/s)."""

    location_mm: float
    swing_mps: float
    pitch_mps: float


@dataclass
class ShotOutcome:
    """What one shot gave: the PLC's report (measured), the solver's truth, timing."""

    shot_id: int
    plan: ShotPlan
    report: dict[str, Any] | None
    hit: Hit | None
    start_ns: int
    end_ns: int
    aborted: str = ""
    states: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """The session JSON's per-shot record."""
        rep = self.report or {}
        res = self.hit.result if self.hit is not None else None
        return {
            "shot": self.shot_id,
            "location_mm": self.plan.location_mm,
            "measured_location_mm": rep.get("measured_location_mm"),
            "pitch_speed_mps": rep.get("pitch_speed_mps"),
            "hit_speed_mps": rep.get("hit_speed_mps"),
            "swing_speed_mps": rep.get("swing_speed_mps"),
            "true_hit_speed_mps": None if res is None else res.hit_speed_m_s,
            "true_location_mm": None if self.hit is None else self.hit.contact.location_m * 1e3,
            "true_swing_speed_mps": None if self.hit is None else self.hit.swing_speed_m_s,
            "true_pitch_speed_mps": None if self.hit is None else self.hit.pitch_speed_m_s,
            "timing_error_ms": rep.get("timing_error_ms"),
            "valid": bool(rep.get("valid", False)) and not self.aborted,
            "reason": self.aborted or rep.get("reason", "no report"),
            "duration_s": (self.end_ns - self.start_ns) * 1e-9,
        }


@dataclass
class Timers:
    """Wall time (s) spent per part of the session."""

    plant: float = 0.0
    solver: float = 0.0
    bus: float = 0.0
    plc: float = 0.0
    log: float = 0.0

    def as_dict(self) -> dict[str, float]:
        """Seconds per part."""
        return dict(self.__dict__)


class Session:
    """The machine, its PLC and the host, stepped together; context manager."""

    def __init__(self, machine: MachineConfig, bat: Bat, ball: Ball, cfg: PlcConfig,
                 seed: int = 0, mesh: str = "coarse", interface: str = "lockstep",
                 on_frame: Callable[[int, can.Message, str], None] | None = None,
                 limits: Limits | None = None, faults: list[Fault] | None = None,
                 reload_feed: bool = True, impact: ImpactProvider | None = None) -> None:
        self.machine, self.bat, self.ball, self.cfg = machine, bat, ball, cfg
        # The operator refills an empty magazine before the next shot, as a lab does; off,
        # the PLC meets the empty feed (Fault.NO_BALL).
        self.reload_feed = reload_feed
        self.notes: list[tuple[int, str]] = []  # (t_ns, text): what the operator did
        self.mesh = mesh
        self.rig = Rig(machine, bat, seed)
        self.db = database()
        channel = f"session-{uuid.uuid4()}"
        opts = {"preserve_timestamps": True} if interface == "virtual" else {}
        self._buses: list[can.BusABC] = []

        def bus(**extra: Any) -> can.BusABC:
            b = can.Bus(interface=interface, channel=channel, **opts, **extra)
            self._buses.append(b)
            return b

        # The nodes only send: the machine receives through the tap. A lockstep bus can be
        # opened send-only; any other bus would keep every frame, so it is emptied each step.
        send_only = {"receive": False} if interface == "lockstep" else {}
        self.node_bus = {d.node: None for d in self.rig.devices}
        for node in self.node_bus:
            self.node_bus[node] = bus(**send_only)
        self._unread = [] if send_only else list(self.node_bus.values())
        # The lockstep batch path (LockstepBus.send_batch, recv_batch): the field nodes are
        # send-only connections of one channel, so any of them sending a step's frames in
        # order reaches every receiver as each node sending its own would.
        first = next(iter(self.node_bus.values()), None)
        self._send_batch = getattr(first, "send_batch", None) if send_only else None
        self._bus_of = {m.frame_id: self.node_bus[m.senders[0]] for m in self.db.messages
                        if m.senders[0] in self.node_bus}  # the bus each device frame goes on
        self.tap = bus()  # the machine's receiver: commands for the devices, and the log
        from ..rig.host import REPORT_FRAMES, HostClient  # part of the session, on its own bus

        # On the lockstep bus the host's controller takes only the PLC's frames for the host
        # (not the ~3600 a second from the field it would read and drop). Not elsewhere:
        # python-can's BusABC.recv(timeout=0) filters in software and returns None at the
        # first frame it drops, so a host reading until None would fall ever further behind.
        host_ids = [self.db.get_message_by_name(n).frame_id for n in (*REPORT_FRAMES, "PlcStatus")]
        filters = [{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in host_ids]
        self.host = HostClient(bus(can_filters=filters) if interface == "lockstep" else bus())
        self.program = ShotSequence(cfg, limits)
        self.runtime = ScanRuntime(bus(), self.program, scan_ns=SCAN_NS)
        self.sender = {m.frame_id: m.senders[0] for m in self.db.messages}
        self.on_frame = on_frame
        # Where set (SessionRecorder.attach_session does), the frames go to the log in one
        # call a step, [(t_ns, frame, sender)] in order, instead of on_frame each.
        self.on_frames: Callable[[list[tuple[int, can.Message, str]]], None] | None = None
        self.after_step: list[Callable[[int], None]] = []  # called with t_ns after each step
        self.timers = Timers()
        self.faults = FaultInjector(faults or [], seed)
        self.machine_step = MachineStep(self.rig, self.faults, ball, mesh, machine.impact_rad,
                                        impact=impact)
        self.hits: list[Hit] = []  # the impacts since the current (or last) shot began
        self.t_ns = 0
        self.frames = 0
        # frames for the log in (time, arrival) order: (t_ns, frame, sender)
        self._pending: list[tuple[int, can.Message, str]] = []
        self._closed = False
        self._frozen = False  # gc.freeze() done by __enter__, undone by close()
        self._thresholds: tuple[int, ...] | None = None  # the collector's, restored at close

    # --------------------------------------------------------------- stepping
    def step(self) -> None:
        """Advance everything by one PLC scan (1 ms)."""
        t = self.t_ns + SCAN_NS
        step = self.machine_step
        w0, solver0 = time.perf_counter(), step.solver_s
        hit = step.advance(t)
        if hit is not None:
            self.hits.append(hit)
        w2 = time.perf_counter()
        solver_s = step.solver_s - solver0
        frames = step.frames(t)
        if self._send_batch is not None:
            self._send_batch(frames)
        else:
            bus_of = self._bus_of
            for msg in frames:
                bus_of[msg.arbitration_id].send(msg)
        w3 = time.perf_counter()
        self.runtime.scan(t)
        w4 = time.perf_counter()
        self.host.read()
        tap = self.tap
        sender_of, pending, n = self.sender.get, self._pending, self.frames
        logged = self.on_frame is not None
        # ~4 a step: locals, not attributes
        received = tap.recv_batch() if self._send_batch is not None else _drained(tap)
        for msg in received:
            sender = sender_of(msg.arbitration_id, "?")
            if sender == "PLC":
                self.machine_step.command(msg, t)
            if logged:
                t_msg = round(msg.timestamp * 1e9)
                if not pending or t_msg >= pending[-1][0]:
                    pending.append((t_msg, msg, sender))  # in order: most frames
                else:  # after the frames of its time that came before it
                    bisect.insort(pending, (t_msg, msg, sender), key=_time)
        self.frames = n + len(received)
        for b in self._unread:
            while b.recv(timeout=0.0) is not None:
                pass
        w5 = time.perf_counter()
        if self.on_frame is not None:
            self._log_until(t)
        for hook in self.after_step:
            hook(t)
        w6 = time.perf_counter()
        tm = self.timers
        tm.plant += w2 - w0 - solver_s
        tm.solver += solver_s
        tm.bus += (w3 - w2) + (w5 - w4)
        tm.plc += w4 - w3
        tm.log += w6 - w5
        self.t_ns = t

    def _log_until(self, t_ns: int) -> None:
        """Hand the log every frame stamped up to t_ns, in time order."""
        if self.on_frame is None:
            return
        # Frames reach the tap in send order; a frame stamped when it has crossed the bus
        # can be sent before one of the devices' earlier frames. The log gets bus order.
        pending, on_frame = self._pending, self.on_frame
        if not pending:
            return
        # all of them, most steps: every frame a step brings is stamped by its end
        k = len(pending) if pending[-1][0] <= t_ns else bisect.bisect_right(
            pending, t_ns, key=_time)
        if self.on_frames is not None:
            if k:  # taken off first: handed over once, even if the log is interrupted
                if k == len(pending):
                    batch, self._pending = pending, []
                else:
                    batch, self._pending = pending[:k], pending[k:]
                self.on_frames(batch)
            return
        i = 0
        try:
            while i < k:  # each frame handed over once, even if the log is interrupted
                t, msg, sender = pending[i]
                i += 1
                on_frame(t, msg, sender)
        finally:
            del pending[:i]

    def run_until(self, done: Callable[[], bool], timeout_ns: int) -> bool:
        """Step until done() or timeout_ns of simulated time; True if done."""
        end = self.t_ns + timeout_ns
        while self.t_ns < end:
            self.step()
            if done():
                return True
        return False

    def reset(self, tries: int = 10) -> bool:
        """Reset the PLC to IDLE (from STOPPED or ABORTED); False if it would not go.

        A reset only takes while the interlocks hold (e-stop released, guard closed), as
        the operator would find: it is tried again once a second.
        """
        for _ in range(tries):
            self.host.command(self.t_ns, Command.RESET)
            if self.run_until(lambda: self.program.state is State.IDLE, 1_000_000_000):
                return True
        return False

    def shot(self, shot_id: int, plan: ShotPlan, mode: Mode = Mode.AUTO) -> ShotOutcome:
        """Request one shot, start it, and wait for the PLC's report."""
        if self.program.state is not State.IDLE and not self.reset():
            return ShotOutcome(shot_id, plan, None, None, self.t_ns, self.t_ns,
                               f"not reset: {self.program.fault.name}", [])
        if not self.program.sup.level("home"):
            # After an abort the bat stays where it stopped: bring it home first.
            self.host.command(self.t_ns, Command.START, Mode.HOME)
            self.run_until(lambda: self.program.state is State.IDLE
                           and self.program.sup.level("home"), 10_000_000_000)
        feed = self.feed
        if (self.reload_feed and feed is not None and feed.balls == 0 and feed.capacity > 0
                and mode is not Mode.DRY_SWING):
            added = feed.load()
            self.notes.append((self.t_ns, f"operator: feed magazine reloaded ({added} balls)"))
        start = self.t_ns
        n_events = len(self.program.events)
        self.hits.clear()  # a BatImpact's histories are large: only this shot's are kept
        self.host.request(self.t_ns, shot_id, plan.swing_mps, plan.pitch_mps, plan.location_mm)
        self.step()
        self.host.command(self.t_ns, Command.START, mode)
        if mode is Mode.PITCH_ONLY and plan.swing_mps == 0:
            # ASTM F2219's stationary bat: the technician sets it at the impact position
            # once the PLC has vented the drive.
            self.run_until(lambda: self.program.state is not State.IDLE, 100_000_000)
            self.run_until(lambda: False, 20_000_000)
            self.rig.plant.drive.place(self.machine.impact_rad)
        self.run_until(lambda: self.host.report(shot_id) is not None
                       or self.program.state is State.ABORTED, SHOT_TIMEOUT_NS)
        aborted = ""
        if self.program.state is State.ABORTED:
            aborted = f"aborted: {self.program.fault.name}"
            self.run_until(lambda: self.host.report(shot_id) is not None, 50_000_000)
        states = [e.text for e in self.program.events[n_events:] if e.kind is Kind.STATE]
        hit = self.hits[0] if self.hits else None
        return ShotOutcome(shot_id, plan, self.host.report(shot_id), hit, start, self.t_ns,
                           aborted, states)

    @property
    def feed(self) -> FeedNode | None:
        """The ball feed's node (its magazine); None on a machine without one."""
        return self.rig.feed

    # --------------------------------------------------------------- closing
    def close(self) -> None:
        """Shut every bus down (idempotent)."""
        if not self._closed:
            self._closed = True
            try:  # the frames still in flight, then what the last step did (if interrupted)
                self._log_until(1 << 62)
                for hook in self.after_step:
                    hook(self.t_ns)
            finally:
                try:
                    for b in self._buses:
                        b.shutdown()
                finally:  # the collector is the process's: given back even if a bus fails
                    if self._frozen:
                        self._frozen = False
                        gc.unfreeze()
                    if self._thresholds is not None:
                        gc.set_threshold(*self._thresholds)
                        self._thresholds = None

    def __enter__(self) -> Session:
        # What lives now (imports, the DBC, the plant, the program) lives as long as the
        # session: frozen (gc.freeze), the collector's full collections, several a shot as a
        # shot's frames pass through, no longer scan it again and again. Unfrozen at close;
        # left alone if someone else froze (plc.gcslack's loop, another session). Both the
        # freeze and the thresholds are process-wide: sessions on threads of one process
        # (which nothing in batrig runs) would share them.
        if gc.get_freeze_count() == 0 and gc.isenabled():
            gc.freeze()
            self._frozen = True
            # A young generation of GEN0_OBJECTS, not 700: a step's frames and messages
            # (short-lived, rarely in cycles) then trigger a tenth as many collections,
            # ~3 % of a lockstep step's CPU; the session's garbage stays that small.
            self._thresholds = gc.get_threshold()
            gc.set_threshold(max(GEN0_OBJECTS, self._thresholds[0]), *self._thresholds[1:])
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_time = itemgetter(0)  # a pending frame's time (ns)


def _drained(bus: can.BusABC) -> list[can.Message]:
    """Every frame the bus has received so far, oldest first (recv(timeout=0) until None)."""
    out = []
    while (msg := bus.recv(timeout=0.0)) is not None:
        out.append(msg)
    return out
