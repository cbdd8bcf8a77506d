"""Nodes that take commands: valve (with brake), ball feed, wheel drives, safety inputs.

The valve, feed and brake are timestamping outputs: a command carries the time to act
(session microseconds), the node executes it on that time (or at once if it came late,
flagging Late), so the PLC can place it finer than its scan.
"""

from __future__ import annotations

from collections import deque

import can
import numpy as np

from plc import fieldbus
from plc.fieldbus import wrap_us

from ..config.devices import StatusSpec
from ..config.pitch import RPM
from ..plant import drive_kernel as k
from ..plant.plant import Plant, PlantChunk
from .base import INSPECT_LAST, Device, act_time_ns
from .sampling_kernel import interp_at

POSITIONS = fieldbus.names("ValveCmd", "Position")  # by raw value: centre, extend, retract
_COMMANDED = fieldbus.choices("ValveStatus", "Commanded")
STATUS_LATENCY_NS = 100_000


class ValveNode(Device):
    """Node VALVE: the 5/3 drive valve; BrakeCmd reverses it (retract) at its act time."""

    node = "VALVE"

    def __init__(self, plant: Plant, rng: np.random.Generator, bitrate: int,
                 heartbeat_s: float, spec: StatusSpec) -> None:
        super().__init__(plant, rng, bitrate, heartbeat_s)
        self.period_ns = round(1e9 / spec.status_hz)
        self._next = 0
        self._pending: list[tuple[int, str, int, bool, str]] = []  # (t, pos, seq, late, kind)
        self.commanded = "retract"
        self.last_seq = 0
        self.acted_ns = 0
        self.late = False
        # (t_ns, position, "valve"/"brake"), the latest for inspection (a session is long)
        self.executed: deque[tuple[int, str, str]] = deque(maxlen=INSPECT_LAST)

    def handle(self, msg: can.Message) -> bool:
        names = {fieldbus.message(n).frame_id: n for n in ("ValveCmd", "BrakeCmd")}
        name = names.get(msg.arbitration_id)
        if name is None:
            return False
        d = self.command(name, msg)
        if d is None:
            return True  # addressed to this node, refused (counted)
        now = self.plant.t_ns
        t, late = act_time_ns(int(d["ActTime_us"]), int(d["Mode"]), now)
        if name == "BrakeCmd":
            self._pending = [p for p in self._pending if p[4] != "brake"]
            if d["Arm"]:
                self._pending.append((t, "retract", int(d["Seq"]), late, "brake"))
        else:
            self._pending.append((t, POSITIONS[int(d["Position"])], int(d["Seq"]), late, "valve"))
        self._pending.sort()
        return True

    def before(self, t_ns: int) -> None:
        while self._pending and self._pending[0][0] < t_ns:
            t, pos, seq, late, kind = self._pending.pop(0)
            if not self.plant.safety_ok:
                continue  # the solenoids have no power: the spool stays spring-centred
            self.plant.drive.command_valve(pos, t)
            self.commanded, self.last_seq, self.acted_ns, self.late = pos, seq, t, late
            self.executed.append((t, pos, kind))
            self._status(t + STATUS_LATENCY_NS, self.plant.drive.spool)

    def _status(self, t_ns: int, spool: float) -> None:
        self.send(t_ns, "ValveStatus", {
            "Spool": round(spool, 2),
            "Commanded": _COMMANDED[self.commanded],
            "BrakePending": int(any(p[4] == "brake" for p in self._pending)),
            "Late": int(self.late),
            "LastSeq": self.last_seq,
            "ActedTime_us": wrap_us(self.acted_ns),
        })

    def _observe(self, chunk: PlantChunk) -> None:
        if self._next > chunk.t1_ns:
            return  # no status due (at 50 Hz, most chunks)
        t, spool = chunk.drive.t_ns, chunk.drive.col(k.C_SPOOL)
        while self._next <= chunk.t1_ns and t.size:
            # np.interp's arithmetic for one point, without its ~3 us of array set-up
            self._status(self._next + STATUS_LATENCY_NS, interp_at(float(self._next), t, spool))
            self._next += self.period_ns

    def _rates(self) -> dict[str, float]:
        return {"ValveStatus": 1e9 / self.period_ns + 10.0}  # + a few commands per second


class FeedNode(Device):
    """Node FEED: the ball feed gate; releases one ball at the act time unless locked."""

    node = "FEED"

    def __init__(self, plant: Plant, rng: np.random.Generator, bitrate: int,
                 heartbeat_s: float, spec: StatusSpec) -> None:
        super().__init__(plant, rng, bitrate, heartbeat_s)
        self.period_ns = round(1e9 / spec.status_hz)
        self._next = 0
        self.capacity = spec.balls  # the magazine's
        self.balls = spec.balls
        self.locked = False
        self.late = False
        self.last_seq = 0
        self.released_ns = 0
        self._pending: list[tuple[int, int, bool]] = []
        # (act time, ball at the wheels), the latest
        self.releases: deque[tuple[int, int]] = deque(maxlen=INSPECT_LAST)

    def handle(self, msg: can.Message) -> bool:
        if msg.arbitration_id != fieldbus.message("FeedCmd").frame_id:
            return False
        d = self.command("FeedCmd", msg)
        if d is None:
            return True
        self.locked = bool(d["Lock"])
        self.last_seq = int(d["Seq"])
        if d["Release"] and not self.locked:
            t, late = act_time_ns(int(d["ActTime_us"]), int(d["Mode"]), self.plant.t_ns)
            self._pending.append((t, int(d["Seq"]), late))
            self._pending.sort()
        self._status(self.plant.t_ns + STATUS_LATENCY_NS)
        return True

    def load(self) -> int:
        """Fill the magazine, as the operator does from the catch net; the balls put in."""
        added = max(0, self.capacity - self.balls)
        self.balls += added
        self._status(self.plant.t_ns + STATUS_LATENCY_NS)  # its ball-ready switch, at once
        return added

    def before(self, t_ns: int) -> None:
        while self._pending and self._pending[0][0] < t_ns:
            t, seq, late = self._pending.pop(0)
            if self.balls <= 0 or self.locked or not self.plant.safety_ok:
                continue
            self.balls -= 1
            arrive = self.plant.pitcher.release(t)
            self.releases.append((t, arrive))
            self.released_ns, self.late, self.last_seq = t, late, seq
            self._status(t + STATUS_LATENCY_NS)

    def _status(self, t_ns: int) -> None:
        self.send(t_ns, "FeedStatus", {
            "BallReady": int(self.balls > 0),
            "Locked": int(self.locked or not self.plant.safety_ok), "Late": int(self.late),
            "BallsLeft": min(self.balls, 255), "LastSeq": self.last_seq,
            "ReleaseTime_us": wrap_us(self.released_ns),
        })

    def _observe(self, chunk: PlantChunk) -> None:
        while self._next <= chunk.t1_ns:
            self._status(self._next)
            self._next += self.period_ns

    def _rates(self) -> dict[str, float]:
        return {"FeedStatus": 1e9 / self.period_ns + 10.0}


class WheelNode(Device):
    """Node WHEELS: the wheel drives take speed setpoints (clamped to their maximum)."""

    node = "WHEELS"

    def handle(self, msg: can.Message) -> bool:
        if msg.arbitration_id != fieldbus.message("WheelCmd").frame_id:
            return False
        d = self.command("WheelCmd", msg)
        if d is None:
            return True
        top = self.plant.machine.pitcher.max_rad_s / RPM
        enable = bool(d["Enable"]) and self.plant.safety_ok  # safe torque off while open
        self.plant.pitcher.set_rpm(min(float(d["UpperRpm"]), top), min(float(d["LowerRpm"]), top),
                                   enable)
        return True

    def _observe(self, chunk: PlantChunk) -> None:
        return

    def _rates(self) -> dict[str, float]:
        return {}


class SafetyNode(Device):
    """Node SAFETY: guard door and e-stop, on every change and periodically."""

    node = "SAFETY"

    def __init__(self, plant: Plant, rng: np.random.Generator, bitrate: int,
                 heartbeat_s: float, spec: StatusSpec) -> None:
        super().__init__(plant, rng, bitrate, heartbeat_s)
        self.period_ns = round(1e9 / spec.status_hz)
        self._next = 0
        self._state = (plant.guard_closed, plant.estop_ok)
        self._changed_ns = 0

    def _observe(self, chunk: PlantChunk) -> None:
        state = (self.plant.guard_closed, self.plant.estop_ok)
        if state != self._state:  # inputs are set between steps; stamp the change there
            self._state, self._changed_ns = state, chunk.t0_ns
            self._send(chunk.t0_ns)
        while self._next <= chunk.t1_ns:
            self._send(self._next)
            self._next += self.period_ns

    def _send(self, t_ns: int) -> None:
        self.send(t_ns + STATUS_LATENCY_NS, "SafetyState", {
            "GuardClosed": int(self._state[0]), "EStopOk": int(self._state[1]),
            "Seq": self.codec("SafetyState").next_seq(), "ChangeTime_us": wrap_us(self._changed_ns),
        })

    def _rates(self) -> dict[str, float]:
        return {"SafetyState": 1e9 / self.period_ns + 10.0}
