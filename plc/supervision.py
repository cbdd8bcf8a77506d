"""Inputs of the test sequence, digested, and the interlocks that trip it.

The supervisor reads each scan's process image: edges with their own timestamps (in
arrival order), switch levels, safety chain, heartbeats of every field node, analog
plausibility. `check` returns the first fault that holds, in order of severity.

The safety relay's SafetyState is E2E-protected and cyclic: only frames that pass their
check reach the supervisor (plc/image.py), N refusals in a row of any protected frame fault
E2E_INVALID, and 3 of SafetyState's cycles without a valid one fault SAFETY_TIMEOUT.
"""

from __future__ import annotations

from collections import deque
from typing import Any

from .config import GATE_CHANNELS, SWITCH_CHANNELS, PlcConfig
from .events import Event, Kind, refused
from .faults import Fault
from .fieldbus import database, message, unwrap_us
from .image import InFrame, ProcessImage
from .states import MOVING, Command, Mode, State
from .stillness import AngleTrack
from .units import MS_NS as MS

ANGLE_STEP_DEG = 0.05  # an angle change smaller than this is noise, not motion
# The shortest flag on the hub (16.5 deg) at the fastest swing (~45 m/s) takes 4 ms; a
# switch's two edges 1 ms apart are a bounce, not the bat.
DEBOUNCE_NS = 1 * MS
FEED_CONFIRM_NS = 50 * MS  # the feed reports a release within its status latency
STILL_BAND_DEG = 0.25  # a bat at rest: the potentiometer's noise (0.02 deg rms) stays inside
TRACK_NS = 1_000 * MS  # angle history kept for still_for (longer than any window asked)
_ANGLES = tuple(f"Angle{i}" for i in range(4))  # AngleSamples' and TorqueSamples' samples
_TORQUES = tuple(f"Torque{i}" for i in range(4))
_SATS = tuple(f"Sat{i}" for i in range(4))  # their saturation flags
_ANGLE_FIELDS = _ANGLES + _SATS
SAMPLES_KEPT = 500  # torque and angle samples a zero or span averages (100 ms of them)
SAFETY_MISSED_CYCLES = 3  # SafetyState cycles without a valid frame before SAFETY_TIMEOUT
_SAFETY_CYCLE_NS = int(message("SafetyState").dbc.attributes["GenMsgCycleTime"].value) * MS
# 3 cycles missed: the 4th frame after the last valid one is due; half a cycle of slack for
# the relay's jitter and the bus's latency
SAFETY_TIMEOUT_NS = SAFETY_MISSED_CYCLES * _SAFETY_CYCLE_NS + _SAFETY_CYCLE_NS // 2


def _samples(frames: deque[InFrame], order: tuple[str, ...]) -> list[float]:
    """The samples of these sample frames, oldest first."""
    return [float(v) for f in frames for v in f.fields(order)]


def _channel(names: tuple[str, ...], value: Any) -> str:
    """The channel an edge frame names; ValueError for a number no channel has."""
    i = int(value)
    if not 0 <= i < len(names):
        raise ValueError(f"channel {i} is not one of 0..{len(names) - 1}")
    return names[i]


class Supervisor:
    """Digested inputs and interlocks of the sequence."""

    def __init__(self, cfg: PlcConfig, heartbeat_timeout_ns: int = 300 * MS,
                 startup_grace_ns: int = 1_000 * MS, frozen_ns: int = 40 * MS,
                 moving_by_ns: int = 60 * MS) -> None:
        self.cfg = cfg
        self.heartbeat_timeout_ns = heartbeat_timeout_ns
        self.grace_ns = startup_grace_ns
        self.frozen_ns = frozen_ns
        self.moving_by_ns = moving_by_ns
        self.nodes = [n.name for n in database().nodes if n.name not in ("PLC", "HOST")]
        self.last_seen: dict[str, int] = {}
        self._node_set = frozenset(self.nodes)
        self._beats = {m.name: m.name[len("Heartbeat_"):] for m in database().messages
                       if m.name.startswith("Heartbeat_")}  # heartbeat frame -> node
        self._all_seen = False  # every node's heartbeat seen at least once
        # Answers that change only when a heartbeat comes in (~10 a second, not every scan):
        # the oldest heartbeat's time and interlock_bits' "every node alive"; None: to be done
        self._oldest: int | None = None
        self._alive: bool | None = None
        # No node can be silent up to this time (ns): the oldest heartbeat's, plus the
        # timeout, when _silent last found every one fresh (a heartbeat only moves it later)
        self._fresh_until = -1
        self.levels = dict.fromkeys(SWITCH_CHANNELS, False)
        self.switch_edges: list[tuple[str, int, int]] = []
        self.gate_edges: list[tuple[str, int, int]] = []
        self.curtain_mm: float | None = None
        self.guard_closed = False
        self.estop_ok = False
        self.host_estop = False
        self.safety_seen = False
        self.safety_at_ns = 0  # when the last valid SafetyState came
        self._healthy_since: int | None = None  # chain healthy in every valid frame since
        self.e2e_failed = ""  # the protected frame refused N times in a row, this scan
        self.regulator_bar = 0.0
        self.wheels_rpm = (0.0, 0.0)
        self.position_mm = -1.0
        self.positioner_ok = False
        self.ball_ready = False
        self.feed_released_ns = 0
        self.chatter = ""
        self._last_edge: dict[str, int] = {}
        self.angle_deg: float | None = None
        self.angle_changed_ns = 0
        self.saturated = False
        self.overtravel = False
        self.torque_offset = 0.0
        self.torque_scale = 1.0
        self.angle_offset = 0.0
        # The last 500 samples of each (125 frames of 4), for a zero or span only: kept as
        # their frames and unpacked when asked for, not ~2500 frames a second as they come
        self._torque_frames: deque[InFrame] = deque(maxlen=SAMPLES_KEPT // 4)
        self._angle_frames: deque[InFrame] = deque(maxlen=SAMPLES_KEPT // 4)
        self._angle_track = AngleTrack(STILL_BAND_DEG, TRACK_NS)
        self._overruns = 0
        self._bad_outputs = 0
        self.output_invalid = False  # an output of the last scan did not encode
        self._start_ns: int | None = None
        self.lost_node = ""
        # What read() takes from each frame it looks into (any other frame is not decoded).
        self._readers = {
            "SwitchEdge": self._switch_edge, "SwitchStates": self._switch_states,
            "GateEdge": self._gate_edge, "CurtainCross": self._curtain,
            "SafetyState": self._safety, "RegulatorStatus": self._regulator,
            "WheelSpeeds": self._wheels, "PositionerStatus": self._positioner,
            "FeedStatus": self._feed,
        }
        # the sample frames (~2500 a second): a few of their signals, unpacked (InFrame.fields)
        self._sample_readers = {"AngleSamples": self._angle, "TorqueSamples": self._torque_samples}

    # ---------------------------------------------------------------- read
    def read(self, image: ProcessImage, now_ns: int) -> None:
        """Digest this scan's frames."""
        if self._start_ns is None:
            self._start_ns = now_ns
            self._alive = None  # the silence of a node never heard counts from here
        if self.switch_edges:  # new lists only after a scan that had edges (most have none)
            self.switch_edges = []
        if self.gate_edges:
            self.gate_edges = []
        self.overtravel = False
        self.e2e_failed = ""
        if image.e2e_now:
            limit = self.cfg.e2e_max_failures
            for rx in image.e2e_now:
                if rx.consecutive >= limit:
                    self.e2e_failed = rx.profile.name
        readers, beats, samples = self._readers, self._beats, self._sample_readers
        for f in image.received:
            name = f.name
            sample = samples.get(name)  # first: most frames are samples (2.5 of ~3.5 a scan)
            if sample is not None:
                try:
                    sample(f, now_ns)
                except ValueError as exc:  # as below
                    image.reject(f, str(exc))
                continue
            node = beats.get(name)
            if node is not None:  # a heartbeat: its node is alive (its State is not read)
                self.last_seen[node] = now_ns
                self._oldest = self._alive = None
                if not self._all_seen:
                    self._all_seen = self._node_set <= self.last_seen.keys()
                continue
            reader = readers.get(name)
            if reader is not None:  # f.signals decodes the frame: only the frames read are
                try:
                    reader(f.signals, now_ns)
                except ValueError as exc:  # a value its bits allow but the field has not
                    image.reject(f, str(exc))
        self.output_invalid = image.bad_outputs > self._bad_outputs
        self._bad_outputs = image.bad_outputs
        if image.overruns > self._overruns:
            self._overruns = image.overruns
            self.scan_overrun = True
        else:
            self.scan_overrun = False

    def _switch_edge(self, s: dict[str, Any], now_ns: int) -> None:
        ch = _channel(SWITCH_CHANNELS, s["Channel"])
        lvl = int(s["Level"])
        t_edge = unwrap_us(int(s["EdgeTime_us"]), now_ns)
        last = self._last_edge.get(ch)
        if last is not None and abs(t_edge - last) < DEBOUNCE_NS:
            self.chatter = ch  # no bat moves a flag across a sector that fast
        self._last_edge[ch] = t_edge
        self.switch_edges.append((ch, lvl, t_edge))
        self._levels(int(s["States"]))
        self.levels[ch] = bool(lvl)  # the edge itself is the freshest word on it
        if ch == "overtravel" and lvl:
            self.overtravel = True

    def _switch_states(self, s: dict[str, Any], now_ns: int) -> None:
        self._levels(int(s["States"]))

    def _gate_edge(self, s: dict[str, Any], now_ns: int) -> None:
        ch = _channel(GATE_CHANNELS, s["Channel"])
        self.gate_edges.append((ch, int(s["Level"]), unwrap_us(int(s["EdgeTime_us"]), now_ns)))

    def _curtain(self, s: dict[str, Any], now_ns: int) -> None:
        if int(s["Valid"]):
            self.curtain_mm = float(s["Location_mm"])

    def _safety(self, s: dict[str, Any], now_ns: int) -> None:
        self.safety_seen = True
        self.safety_at_ns = now_ns
        self.guard_closed = bool(s["GuardClosed"])
        self.estop_ok = bool(s["EStopOk"])
        if not (self.guard_closed and self.estop_ok):
            self._healthy_since = None
        elif self._healthy_since is None:
            self._healthy_since = now_ns

    def safety_stale(self, now_ns: int) -> bool:
        """True once the relay, heard before, has sent no valid SafetyState for 3 cycles."""
        return self.safety_seen and now_ns - self.safety_at_ns > SAFETY_TIMEOUT_NS

    def safety_healthy(self, now_ns: int) -> bool:
        """True when every valid SafetyState for `safety_healthy_ms` said guard closed and
        e-stop released, and the latest is fresh: what a reset of the e-stop needs."""
        since = self._healthy_since
        if since is None or self.safety_stale(now_ns):
            return False
        return now_ns - since >= self.cfg.safety_healthy_ms * MS

    def _regulator(self, s: dict[str, Any], now_ns: int) -> None:
        self.regulator_bar = float(s["Output_bar"])

    def _wheels(self, s: dict[str, Any], now_ns: int) -> None:
        self.wheels_rpm = (float(s["Upper_rpm"]), float(s["Lower_rpm"]))

    def _positioner(self, s: dict[str, Any], now_ns: int) -> None:
        self.position_mm = float(s["Position_mm"])
        self.positioner_ok = bool(s["InPosition"])

    def _feed(self, s: dict[str, Any], now_ns: int) -> None:
        self.ball_ready = bool(s["BallReady"])
        self.feed_released_ns = unwrap_us(int(s["ReleaseTime_us"]), now_ns)

    def _torque_samples(self, f: InFrame, now_ns: int) -> None:
        self._torque_frames.append(f)
        if not self.saturated:  # latched: once set, only clear() resets it
            s0, s1, s2, s3 = f.fields(_SATS)
            self.saturated = bool(s0 or s1 or s2 or s3)

    def _levels(self, bits: int) -> None:
        for i, ch in enumerate(SWITCH_CHANNELS):
            self.levels[ch] = bool(bits >> i & 1)

    def _angle(self, f: InFrame, now_ns: int) -> None:
        a0, a1, a2, a3, s0, s1, s2, s3 = f.fields(_ANGLE_FIELDS)
        self._angle_frames.append(f)
        if not self.saturated:  # latched: once set, only clear() resets it
            self.saturated = bool(s0 or s1 or s2 or s3)
        newest = float(a3)
        # float() of the extremes, not of each sample: the same numbers (float() keeps order)
        self._angle_track.add(now_ns, float(min(a0, a1, a2, a3)),
                              float(max(a0, a1, a2, a3)))  # keeps TRACK_NS of them
        if self.angle_deg is None or abs(newest - self.angle_deg) > ANGLE_STEP_DEG:
            self.angle_deg = newest
            self.angle_changed_ns = now_ns

    # -------------------------------------------------------------- queries
    def level(self, channel: str) -> bool:
        """Current level of a proximity switch."""
        return self.levels[channel]

    def pressure_ok(self, setpoint_bar: float) -> bool:
        """Regulator output within tolerance of its setpoint."""
        return abs(self.regulator_bar - setpoint_bar) <= self.cfg.timing.pressure_tolerance_bar

    def wheels_ok(self, rpm: float) -> bool:
        """Both wheels within tolerance of the setpoint."""
        tol = self.cfg.timing.wheel_tolerance * rpm
        upper, lower = self.wheels_rpm
        return abs(upper - rpm) <= tol and abs(lower - rpm) <= tol

    def in_position(self, target_mm: float) -> bool:
        """The positioner at rest on its target (0.5 mm: one count of its frame is 0.1)."""
        return self.positioner_ok and abs(self.position_mm - target_mm) <= 0.5

    def still_for(self, window_ns: int, now_ns: int) -> bool:
        """The bat angle stayed within STILL_BAND_DEG over the last window_ns."""
        return self._angle_track.still_for(window_ns, now_ns)

    def interlock_bits(self, rpm: float, pressure_bar: float) -> int:
        """PlcStatus.Interlocks (see the DBC's PlcStatus) against the current setpoints."""
        alive = self._alive
        if alive is None:
            alive = self._alive = self._silent(None) is None
        # bit i set when the i-th condition holds, in the DBC's PlcStatus's order (every
        # flag is a bool: each is set from bool() or a comparison)
        return (self.guard_closed | ((self.estop_ok and not self.host_estop) << 1)
                | (self.levels["home"] << 2) | ((rpm > 0 and self.wheels_ok(rpm)) << 3)
                | (self.pressure_ok(pressure_bar) << 4) | (self.positioner_ok << 5)
                | (self.ball_ready << 6) | (alive << 7))

    def _silent(self, now_ns: int | None) -> str | None:
        if now_ns is None:
            now_ns = max(self.last_seen.values(), default=0)
        if self._all_seen:
            if self._oldest is None:
                self._oldest = min(self.last_seen.values())
            if now_ns - self._oldest <= self.heartbeat_timeout_ns:
                self._fresh_until = self._oldest + self.heartbeat_timeout_ns
                return None  # every node's heartbeat is fresh (the common case)
        for node in self.nodes:
            seen = self.last_seen.get(node, self._start_ns or 0)
            if now_ns - seen > self.heartbeat_timeout_ns:
                return node
        return None

    # ----------------------------------------------------------- interlocks
    def check(self, image: ProcessImage, now_ns: int, state: State, shot: Any) -> Fault:
        """The first fault that holds now, or Fault.NONE."""
        # No grace for the e-stop: once the safety relay has spoken, a broken chain trips.
        # (A relay that never speaks is caught by its heartbeat.)
        if (self.safety_seen and not self.estop_ok) or self.host_estop:
            return Fault.ESTOP
        moving = state in MOVING
        if moving and not self.guard_closed:
            return Fault.GUARD_OPEN
        if self.overtravel:
            return Fault.OVERTRAVEL
        if self.e2e_failed and state is not State.ABORTED:
            return Fault.E2E_INVALID
        if now_ns > self._fresh_until and now_ns - (self._start_ns or 0) > self.grace_ns:
            node = self._silent(now_ns)
            if node is not None and state not in (State.STOPPED, State.ABORTED):
                self.lost_node = node
                return Fault.HEARTBEAT_LOST
        if self.safety_stale(now_ns):
            self._healthy_since = None  # a silent chain is not a healthy one
            if state not in (State.STOPPED, State.ABORTED):
                return Fault.SAFETY_TIMEOUT
        if self.scan_overrun and state is not State.ABORTED:
            return Fault.SCAN_OVERRUN
        if self.output_invalid and state is not State.ABORTED:
            return Fault.OUTPUT_INVALID
        if moving and self.saturated:
            return Fault.SENSOR_RANGE
        if moving and self.chatter:
            return Fault.SWITCH_CHATTER
        release = getattr(shot, "release_ns", None)
        if release is not None and moving and now_ns > release + FEED_CONFIRM_NS and (
            self.feed_released_ns < release - MS
        ):
            return Fault.FEED_JAM
        # Valve open and the bat driven toward the ball: after the impact zone the impact
        # itself may stall a (simulated) machine, and the brake takes over anyway.
        if shot is not None and shot.fire_ns is not None and shot.mode is not Mode.PITCH_ONLY and (
            state is State.FIRE or (state is State.SWING and shot.iz_rise_ns is None)
        ):
            # 60 ms after the valve acts even the slowest swing has turned degrees; from
            # then on the angle must keep changing while the valve drives the bat.
            last_move = max(self.angle_changed_ns, shot.fire_ns)
            if now_ns > shot.fire_ns + self.moving_by_ns and now_ns - last_move > self.frozen_ns:
                return Fault.ANGLE_FROZEN
        return Fault.NONE

    def clear(self) -> None:
        """Forget latched conditions on reset (the e-stop must be released by then)."""
        self.saturated = False
        self.chatter = ""
        self.host_estop = False

    def calibrate_sensor(self, cmd: Command, span_ref: float, state: State, now_ns: int,
                         log: list[Event]) -> None:
        """Zero the torque and angle, or span the torque; only at rest at home."""
        if state not in (State.IDLE, State.STOPPED) or not self.levels["home"] or not (
            self.still_for(200 * MS, now_ns)
        ) or not self._torque_frames:
            log.append(refused(now_ns, cmd.name.lower(), "the bat must be home and still"))
            return
        torques = _samples(self._torque_frames, _TORQUES)
        mean = sum(torques) / len(torques)
        if cmd is Command.ZERO:
            self.torque_offset = mean
            angles = _samples(self._angle_frames, _ANGLES)
            self.angle_offset = sum(angles) / len(angles) if angles else 0.0
            log.append(Event(Kind.ZERO, now_ns, {"torque_nm": mean,
                                                 "angle_offset_deg": self.angle_offset}))
        elif abs(mean - self.torque_offset) > 1.0:
            self.torque_scale = span_ref / (mean - self.torque_offset)
            log.append(Event(Kind.SPAN, now_ns, {"torque_scale": self.torque_scale}))
        else:
            log.append(refused(now_ns, "span", "no reference torque applied"))
