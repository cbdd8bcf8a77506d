"""The test sequence: the PLC program that times pitch, swing and braking from CAN frames.

Firing order (docs/design.md §3): the valve opens first; the ball feed gets a scheduled command
for the moment computed from the progress switch's edge and the calibration, so that feed
latency + wheel transit + flight end when the bat reaches the impact angle; the brake is
scheduled at the brake-zone switch's edge. Edges are timed by their own timestamps, not
by the scan that saw them. After each valid shot the release is corrected by part of the
timing error measured with the light gates, so the error falls over a session.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .config import PlcConfig
from .events import Event, Kind, refused, transition
from .faults import Fault
from .fieldbus import choices, message, wrap_us
from .image import ProcessImage
from .report import shot_report
from .shot import Reason, Shot
from .states import MOVING, Command, Mode, State
from .supervision import Supervisor
from .units import MS_NS as MS

TURN_BAND_DEG = 1.0  # the bat has turned back once its angle is this far below its peak
# The value tables of ValveCmd (Position, Mode); BrakeCmd's and FeedCmd's Mode tables are
# the same (tests/test_plc_dbc.py checks it).
_POSITION, _TIMING = choices("ValveCmd", "Position"), choices("ValveCmd", "Mode")
VALVE_CENTRE, VALVE_EXTEND, VALVE_RETRACT = (_POSITION[p] for p in ("centre", "extend", "retract"))
AT_TIME, NOW = _TIMING["at_time"], _TIMING["now"]
_CHAIN = (Fault.ESTOP, Fault.GUARD_OPEN, Fault.SAFETY_TIMEOUT)  # the safety chain's faults
_TARGET = message("PositionerCmd").get_signal_by_name("Target_mm")  # the positioner's travel
_HOST_FRAMES = frozenset(("ShotRequest", "HostCommand"))  # what the host sends the PLC


@dataclass(frozen=True)
class Limits:
    """Timeouts and tolerances of the sequence (ns unless named otherwise)."""

    prepare_timeout_ns: int = 15_000 * MS  # wheels need ~5 s from rest to 3400 rpm
    settle_ns: int = 100 * MS  # conditions must hold this long before firing
    switch_window_ns: int = 300 * MS  # impact-zone and brake-zone edges after progress
    stop_window_ns: int = 30 * MS  # bat still for this long: stopped
    stop_timeout_ns: int = 1_000 * MS
    vent_ns: int = 300 * MS  # valve centred and pressure lowered before the return
    vent_timeout_ns: int = 3_000 * MS  # ... or this long, if the regulator cannot relieve
    home_still_ns: int = 200 * MS  # at home and still this long before the next shot
    return_timeout_ns: int = 8_000 * MS
    abort_brake_ns: int = 300 * MS  # stop category 1: brake this long, then exhaust
    timing_error_max_ns: int = 2 * MS  # a ball later or earlier than this misses the angle
    correction_gain: float = 0.7  # fraction of the measured timing error taken out per shot
    correction_max_ns: int = 20 * MS
    learn_max_ns: int = 10 * MS
    return_pressure_bar: float = 0.3  # low pressure for the return and jogging
    pitch_only_wait_ns: int = 1_000 * MS


class ShotSequence:
    """The PLC program: host interface, interlocks, the shot sequence, manual modes."""

    def __init__(self, cfg: PlcConfig, limits: Limits | None = None) -> None:
        self.cfg = cfg
        self.lim = limits or Limits()
        self.state = State.STOPPED
        self.fault = Fault.NONE
        self.mode = Mode.AUTO
        self.sup = Supervisor(cfg)
        self.request: Shot | None = None
        self.shot: Shot | None = None
        self.last_report: dict[str, Any] = {}
        self.correction_ns = 0
        self.balls_used = 0
        self.events: list[Event] = []  # what happened, for the log
        self._entered_ns = 0
        self._host_seq: int | None = None
        self._request_id: int | None = None
        # each command frame's Seq: the E2E alive counter, +1 every frame sent (plc/e2e.py)
        self._seq = dict.fromkeys(("ValveCmd", "BrakeCmd", "FeedCmd", "RegulatorCmd", "WheelCmd",
                                   "PositionerCmd"), 0)
        self._setpoints = {"pressure": 0.0, "rpm": 0.0, "wheels": 0, "target": 0.0, "aim": 0}
        self._next_refresh_ns = 0
        self._next_status_ns = 0
        self._status_key: tuple = ()
        self._status_seq = 0
        self._hold_since: int | None = None
        self._jog = 0
        self._jogging = -1
        self._retracting = False
        self._peak = (0.0, 0)
        self._cmds: list[tuple[str, dict[str, Any]]] = []
        self._entry_done = False
        self._steps = {s: getattr(self, f"_in_{s.name.lower()}") for s in State}  # per state

    # ----------------------------------------------------------------- the scan
    def scan(self, image: ProcessImage, now_ns: int) -> None:
        """One scan: inputs, supervision, the state's step, outputs."""
        self.now = now_ns
        self.sup.read(image, now_ns)
        self._host(image)
        if self.shot is not None:
            self._collect(self.shot)  # the ball's gates, whatever the bat is doing
        fault = self.sup.check(image, now_ns, self.state, self.shot)
        if fault is not Fault.NONE:
            self._trip(fault)
        self._steps[self.state]()
        self._outputs(image)

    # ------------------------------------------------------------ transitions
    def _goto(self, state: State, why: str = "", fault: Fault = Fault.NONE) -> None:
        self.events.append(transition(self.now, self.state, state, why, fault))
        self.state = state
        self._entered_ns = self.now
        self._entry_done = False
        self._hold_since = None

    def _entry(self) -> bool:
        """True once, on the first scan in a state."""
        if self._entry_done:
            return False
        self._entry_done = True
        return True

    def _trip(self, fault: Fault) -> None:
        if self.state in (State.ABORTING, State.ABORTED, State.STOPPED):
            if fault is Fault.ESTOP:
                self.fault = Fault.ESTOP  # latched even when already safe
            return
        self.fault = fault
        if self.shot is not None:
            self.shot.reason = Reason.ABORTED
        self._goto(State.ABORTING, fault=fault)

    # ------------------------------------------------------------------- host
    def _host(self, image: ProcessImage) -> None:
        host = [f for f in image.received if f.name in _HOST_FRAMES]
        if not host:
            return  # the host's frames come a few times a session: most scans have none
        requests = [f for f in host if f.name == "ShotRequest"]  # image.events() of each
        commands = [f for f in host if f.name == "HostCommand"]
        for frame in requests:
            sid = int(frame.signals["ShotId"])
            if sid == self._request_id:
                continue
            self._request_id = sid
            self._accept_request(sid, frame.signals)
        for frame in commands:
            seq = int(frame.signals["Seq"])
            if seq == self._host_seq:
                continue
            self._host_seq = seq
            try:
                cmd = Command(int(frame.signals["Command"]))
                if cmd is Command.START:
                    Mode(int(frame.signals["Mode"]))
            except ValueError as exc:  # a number the host interface does not define
                image.reject(frame, str(exc))
                self.events.append(refused(self.now, "host command", str(exc)))
                continue
            self._command(cmd, frame.signals)

    def _accept_request(self, sid: int, sig: dict[str, Any]) -> None:
        shot = Shot(sid, float(sig["SwingSpeed_mps"]), float(sig["PitchSpeed_mps"]),
                    float(sig["Location_mm"]), Mode.AUTO)
        try:
            if not _TARGET.minimum <= shot.location_mm <= _TARGET.maximum:
                raise ValueError(f"Location_mm = {shot.location_mm:g} is outside the "
                                 f"positioner's {_TARGET.minimum:g}..{_TARGET.maximum:g}")
            shot.pressure_bar = self.cfg.pressure_for(shot.swing_mps) if shot.swing_mps else 0.0
            shot.rpm = self.cfg.rpm_for(shot.pitch_mps) if shot.pitch_mps else 0.0
        except ValueError as exc:  # PlcConfigError: outside the calibrated tables
            self.events.append(refused(self.now, f"shot {sid}", str(exc)))
            shot.reason = Reason.REQUEST_OUT_OF_RANGE
            self._report(shot, measured=False)
            return
        self.request = shot
        self.events.append(Event(Kind.REQUEST, self.now, {
            "shot_id": sid, "swing_mps": shot.swing_mps, "pitch_mps": shot.pitch_mps,
            "location_mm": shot.location_mm}))

    def _command(self, cmd: Command, sig: dict[str, Any]) -> None:
        if cmd is Command.ESTOP:
            self.sup.host_estop = True
        elif cmd is Command.STOP:
            if self.state in MOVING:
                self._trip(Fault.HOST_STOP)
            elif self.state not in (State.ABORTING, State.ABORTED):
                self._goto(State.STOPPED, "stop")
        elif cmd is Command.RESET and self.state in (State.STOPPED, State.ABORTED):
            self.sup.host_estop = False
            self._goto(State.RESETTING, "reset")
        elif cmd is Command.START and self.state is State.IDLE:
            self._start(Mode(int(sig["Mode"])))
        elif cmd is Command.JOG and self.state in (State.IDLE, State.JOG):
            self._jog = int(sig["JogDir"])
            if self._jog and self.state is State.IDLE:
                self._manual(State.JOG)
        elif cmd in (Command.ZERO, Command.SPAN):
            self.sup.calibrate_sensor(cmd, float(sig["SpanRef"]), self.state, self.now,
                                      self.events)

    def _manual(self, state: State) -> None:
        """Jog or home: refused unless the guard is closed and the e-stop released."""
        if not self.sup.guard_closed or not self.sup.estop_ok:
            self.events.append(refused(self.now, state.name, "guard or e-stop"))
            return
        self._goto(state, "manual")

    def _start(self, mode: Mode) -> None:
        self.mode = mode
        if mode is Mode.HOME:
            self._manual(State.HOMING)
            return
        if self.request is None:
            self.events.append(refused(self.now, "start", "no shot requested"))
            return
        shot, self.request = self.request, None
        shot.mode = mode
        self.shot = shot
        if mode is not Mode.PITCH_ONLY and not self.sup.level("home"):
            self._trip(Fault.BAT_NOT_HOME)
            return
        self._goto(State.STARTING, f"shot {shot.shot_id} ({mode.name.lower()})")

    # ---------------------------------------------------------------- states
    def _in_stopped(self) -> None:
        if self._entry():
            self._safe()

    def _in_resetting(self) -> None:
        if self._entry():
            self._safe()
        # A safety-chain fault (e-stop, guard, a silent relay) stays latched until the relay
        # has reported the chain healthy for cfg.safety_healthy_ms in valid frames: a reset
        # during a bounce waits it out. Any other fault needs the chain healthy now.
        if self.sup.safety_healthy(self.now) if self.fault in _CHAIN else (
                self.sup.estop_ok and self.sup.guard_closed):
            self.fault = Fault.NONE
            self.sup.clear()
            self._goto(State.IDLE, "interlocks hold")

    def _in_idle(self) -> None:
        # The bat is held at home by the valve in retract (the rod chamber pressurised),
        # as the calibration's swings start: firing then reverses the valve.
        if self._entry():
            self._valve(VALVE_RETRACT, NOW)

    def _in_starting(self) -> None:
        shot = self.shot
        if self._entry():
            swing = shot.mode is not Mode.PITCH_ONLY
            pitch = shot.mode is not Mode.DRY_SWING
            self._setpoints.update(pressure=shot.pressure_bar if swing else 0.0,
                                   rpm=shot.rpm if pitch else 0.0, wheels=int(pitch),
                                   target=shot.location_mm, aim=1)
            self._next_refresh_ns = self.now
            if not swing:
                # Pitch only (the stationary-bat test, or into the catcher): the drive is
                # vented so that a bat set at the impact angle stays there, free to turn.
                self._valve(VALVE_CENTRE, NOW)
        unmet = self._unmet(shot)
        if not unmet:
            self._goto(State.READY, "prepared")
        elif self.now - self._entered_ns > self.lim.prepare_timeout_ns:
            self._trip(unmet[0])

    def _unmet(self, shot: Shot) -> list[Fault]:
        """Prepare conditions not met yet, as the fault each would become."""
        s = self.sup
        out = []
        if shot.mode is not Mode.PITCH_ONLY:
            if not s.pressure_ok(shot.pressure_bar):
                out.append(Fault.PRESSURE_NOT_AT_SETPOINT)
            if not s.level("home") or not s.still_for(self.lim.home_still_ns, self.now):
                out.append(Fault.BAT_NOT_HOME)
        if shot.mode is not Mode.DRY_SWING:
            if not s.wheels_ok(shot.rpm):
                out.append(Fault.WHEELS_NOT_AT_SPEED)
            if not s.ball_ready:
                out.append(Fault.NO_BALL)
        if not s.in_position(shot.location_mm):
            out.append(Fault.POSITIONER_TIMEOUT)
        if not s.guard_closed:
            out.append(Fault.GUARD_OPEN)
        return out

    def _in_ready(self) -> None:
        if self._unmet(self.shot):
            self._goto(State.STARTING, "a condition dropped")
            return
        if self.now - self._entered_ns >= self.lim.settle_ns:
            self._goto(State.FIRE, "settled")

    def _in_fire(self) -> None:
        shot = self.shot
        lead = int(self.cfg.timing.command_lead_s * 1e9)
        if self._entry():
            shot.fire_ns = self.now + lead
            # The drive's pressure at the moment it fires sets the swing; once the valve is
            # open the reservoir sags, so it is read now, not when the release is planned.
            shot.fire_pressure_bar = self.sup.regulator_bar
            self._feed(release=False, lock=False)
            if shot.mode is Mode.PITCH_ONLY:
                shot.release_ns = shot.fire_ns
                self._feed(release=True, lock=False, at=shot.release_ns)
                self.balls_used += 1
            else:
                self._valve(VALVE_EXTEND, AT_TIME, shot.fire_ns)
        if shot.mode is Mode.PITCH_ONLY:
            if self.now - shot.fire_ns > self.lim.pitch_only_wait_ns:
                self._goto(State.COMPLETE, "pitch done")
            return
        # An impact-zone or brake-zone edge before the progress edge means the progress
        # switch was not seen: that is the fault to name.
        edge = self._switch_edges(("progress",), forbidden=("impact_zone", "brake_zone"),
                                  fault=Fault.SWITCH_MISSING)
        if edge is not None:
            shot.progress_ns = edge
            self._schedule_release(shot, lead)
            self._goto(State.SWING, "progress switch")
        elif self.now - shot.fire_ns > self.cfg.timing.swing_timeout_s * 1e9:
            self._trip(Fault.SWITCH_MISSING)

    def _schedule_release(self, shot: Shot, lead: int) -> None:
        if shot.mode is Mode.DRY_SWING:
            return
        flag_ns = shot.progress_ns - self.cfg.sensing.switch_delay_s * 1e9
        # The tables are looked up at what the machine measures now, not at the setpoints:
        # wheels 0.5 % off their setpoint move the ball's arrival by ~0.4 ms.
        pressure = self._clamped(shot.fire_pressure_bar, "swing", "pressure_bar")
        rpm = self._clamped(sum(self.sup.wheels_rpm) / 2, "pitch", "wheel_rpm")
        delay = self.cfg.release_delay_s(pressure, rpm) * 1e9
        release = int(round(flag_ns + delay - self.correction_ns))
        if release < self.now + lead:
            shot.reason = Reason.RELEASE_TOO_LATE
            self.events.append(Event(Kind.LATE_RELEASE, self.now, {"release_ns": release}))
            return
        shot.release_ns = release
        self._feed(release=True, lock=False, at=release)
        self.balls_used += 1

    def _clamped(self, value: float, table: str, key: str) -> float:
        rows = getattr(self.cfg, table)
        return min(max(value, getattr(rows[0], key)), getattr(rows[-1], key))

    def _in_swing(self) -> None:
        shot = self.shot
        if shot.iz_rise_ns is None:
            shot.iz_rise_ns = self._switch_edges(("impact_zone",), forbidden=("brake_zone",))
        if shot.iz_rise_ns is not None and shot.iz_fall_ns is None:
            shot.iz_fall_ns = self._switch_edges(("impact_zone",), level=0,
                                                 forbidden=("brake_zone",))
        if self.state is not State.SWING:
            return  # an out-of-order edge tripped
        if shot.iz_fall_ns is not None:
            edge = self._switch_edges(("brake_zone",))
            if edge is not None:
                shot.brake_ns = edge
                act = max(int(edge + self.cfg.timing.brake_delay_s * 1e9), self.now)
                self._brake(act)
                self._goto(State.BRAKE, "brake zone")
                return
        if self.now - shot.progress_ns > self.lim.switch_window_ns:
            self._trip(Fault.SWITCH_MISSING)

    def _in_brake(self) -> None:
        # The reversed valve stops the bat and would then drive it back home at pressure:
        # at the turn (the angle back below its peak) the valve is centred at once.
        shot = self.shot
        if self._entry():
            self._peak = (self.sup.angle_deg or 0.0, self.now)
        angle = self.sup.angle_deg
        if angle is not None and angle > self._peak[0]:
            self._peak = (angle, self.now)
        turned = angle is not None and angle < self._peak[0] - TURN_BAND_DEG
        still = self.sup.still_for(self.lim.stop_window_ns, self.now) and (
            self.now - self._entered_ns > self.lim.stop_window_ns
        )
        if turned or still or self.now - self._entered_ns > self.lim.stop_timeout_ns:
            shot.stop_ns = self._peak[1] if turned else self.now
            self._valve(VALVE_CENTRE, NOW)
            why = "bat turned" if turned else "bat stopped" if still else "stop timeout"
            self._goto(State.RETURN, why)

    def _in_return(self) -> None:
        # Lower the pressure with the valve centred first: reversed at full pressure, the
        # rod chamber's air would throw the bat home at swing speed and it would bounce.
        if self._entry():
            self._setpoints["pressure"] = self.lim.return_pressure_bar
            self._next_refresh_ns = self.now
            self._retracting = False
        since = self.now - self._entered_ns
        vented = self.sup.regulator_bar <= self.lim.return_pressure_bar + 0.1
        if not self._retracting and since >= self.lim.vent_ns and (
            vented or since >= self.lim.vent_timeout_ns
        ):
            self._valve(VALVE_RETRACT, NOW)
            self._retracting = True
        # Home, and at rest there: the next swing must start from the calibration's state.
        if self._retracting and self.sup.level("home") and self.sup.still_for(
            self.lim.home_still_ns, self.now
        ):
            self._goto(State.COMPLETE, "home")  # the valve stays in retract: it holds it
        elif since > self.lim.return_timeout_ns:
            self._trip(Fault.RETURN_TIMEOUT)

    def _in_complete(self) -> None:
        shot = self.shot
        self._report(shot, measured=True)
        self.shot = None
        self._goto(State.IDLE, f"shot {shot.shot_id} reported")

    def _in_aborting(self) -> None:
        if self._entry():
            moving = self.shot is not None and self.shot.fire_ns is not None
            if moving:
                self._brake(self.now)
            else:
                self._valve(VALVE_CENTRE, NOW)
            self._feed(release=False, lock=True)
            self._setpoints.update(pressure=0.0, rpm=0.0, wheels=0, aim=0)
            self._next_refresh_ns = self.now
        if self.now - self._entered_ns >= self.lim.abort_brake_ns:
            self._valve(VALVE_CENTRE, NOW)
            if self.shot is not None:
                self._report(self.shot, measured=True)
                self.shot = None
            self._goto(State.ABORTED, fault=self.fault)

    def _in_aborted(self) -> None:
        if self._entry():
            self._safe()

    def _in_jog(self) -> None:
        if self._entry():
            self._setpoints["pressure"] = self.lim.return_pressure_bar
            self._next_refresh_ns = self.now
            self._jogging = -1
        if self._jog != self._jogging:
            self._jogging = self._jog
            position = {1: VALVE_EXTEND, 2: VALVE_RETRACT}.get(self._jog, VALVE_CENTRE)
            self._valve(position, NOW)
            if position == VALVE_CENTRE:
                self._goto(State.IDLE, "jog stopped")

    def _in_homing(self) -> None:
        if self._entry():
            self._setpoints["pressure"] = self.lim.return_pressure_bar
            self._valve(VALVE_RETRACT, NOW)
        if self.sup.level("home") and self.sup.still_for(self.lim.home_still_ns, self.now):
            self._goto(State.IDLE, "home")
        elif self.now - self._entered_ns > self.lim.return_timeout_ns:
            self._trip(Fault.RETURN_TIMEOUT)

    # -------------------------------------------------------------- helpers
    def _switch_edges(self, channels: tuple[str, ...], level: int = 1,
                      forbidden: tuple[str, ...] = (),
                      fault: Fault = Fault.SWITCH_ORDER) -> int | None:
        """Time (ns) of this scan's first edge of a channel to `level`; trips on disorder."""
        for ch, lvl, t in self.sup.switch_edges:
            if ch in forbidden and lvl == 1:
                self._trip(fault)
                return None
            if ch in channels and lvl == level:
                return t
        return None

    def _collect(self, shot: Shot) -> None:
        for ch, lvl, t in self.sup.gate_edges:
            if lvl == 1:
                shot.gates[ch].append(t)
        if self.sup.curtain_mm is not None:
            if shot.curtain_mm is None:  # the pitched ball; the hit ball crosses it later
                shot.curtain_mm = self.sup.curtain_mm
            self.sup.curtain_mm = None

    def _valve(self, position: int, mode: int, at: int | None = None) -> None:
        self._cmd("ValveCmd", {"Position": position, "Mode": mode,
                               "ActTime_us": wrap_us(self.now if at is None else at)})

    def _feed(self, release: bool, lock: bool, at: int | None = None) -> None:
        self._cmd("FeedCmd", {"Release": int(release), "Lock": int(lock),
                              "Mode": NOW if at is None else AT_TIME,
                              "ActTime_us": wrap_us(self.now if at is None else at)})

    def _cmd(self, name: str, signals: dict[str, Any]) -> None:
        self._cmds.append((name, self._counted(name, signals)))

    def _counted(self, name: str, signals: dict[str, Any]) -> dict[str, Any]:
        """The signals with the frame's next Seq, for a command frame that counts."""
        if name in self._seq:
            self._seq[name] = (self._seq[name] + 1) % 256
            signals = {**signals, "Seq": self._seq[name]}
        return signals

    def _safe(self) -> None:
        """The safe outputs: valve centred, feed locked, wheels off, no pressure."""
        self._valve(VALVE_CENTRE, NOW)
        self._feed(release=False, lock=True)
        self._setpoints.update(pressure=0.0, rpm=0.0, wheels=0, aim=0)
        self._next_refresh_ns = self.now

    def _brake(self, act: int) -> None:
        self._cmd("BrakeCmd", {"Arm": 1, "Mode": AT_TIME, "ActTime_us": wrap_us(act)})

    def _report(self, shot: Shot, measured: bool) -> None:
        self.last_report = shot_report(self.cfg, shot, measured, self.lim.timing_error_max_ns)
        for name, signals in self.last_report["frames"]:
            self._cmds.append((name, signals))
        err = self.last_report.get("timing_error_ns")
        # Learn from every measured shot, a mistimed one most of all, but not from a figure
        # no real shot gives (a lost or extra gate edge pairs the wrong ones).
        if (measured and shot.reason != Reason.ABORTED and err is not None
                and abs(err) < self.lim.learn_max_ns):
            step = self.lim.correction_gain * err
            lim = self.lim.correction_max_ns
            self.correction_ns = int(max(-lim, min(lim, self.correction_ns + step)))
        self.events.append(Event(Kind.REPORT, self.now, {
            "shot_id": shot.shot_id, "summary": self.last_report["summary"],
            "valid": bool(self.last_report.get("valid")), "timing_error_ns": err}))

    def _outputs(self, image: ProcessImage) -> None:
        if self._cmds:  # commands come with transitions: most scans have none
            for name, signals in self._cmds:
                image.send(name, signals)
            self._cmds = []
        sp = self._setpoints
        if self.now >= self._next_refresh_ns:
            image.send("RegulatorCmd", self._counted("RegulatorCmd",
                                                     {"Setpoint_bar": sp["pressure"]}))
            image.send("WheelCmd", self._counted("WheelCmd", {
                "UpperRpm": sp["rpm"], "LowerRpm": sp["rpm"], "Enable": sp["wheels"]}))
            image.send("PositionerCmd", self._counted("PositionerCmd", {
                "Target_mm": sp["target"], "Enable": sp["aim"]}))
            self._next_refresh_ns = self.now + 100 * MS
        bits = self.sup.interlock_bits(sp["rpm"], sp["pressure"])
        key = (self.state, self.fault, self.mode, bits, self.balls_used)
        if self.now >= self._next_status_ns or key != self._status_key:
            self._status_seq = (self._status_seq + 1) % 256
            image.send("PlcStatus", {
                "State": int(self.state), "Fault": int(self.fault), "Mode": int(self.mode),
                "Interlocks": bits,
                "ShotId": 0 if self.shot is None else self.shot.shot_id,
                "BallsUsed": min(self.balls_used, 65535), "Seq": self._status_seq,
            })
            self._status_key = key
            self._next_status_ns = self.now + 20 * MS
