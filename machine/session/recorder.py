"""What a session writes to its MCAP log, on top of machine/log/writer.py's SessionLog.

The session hands every CAN frame to `can_frame`; this module adds the bat's joint state
(angle, speed, torque from the potentiometer and torque-cell frames), the PLC's state
changes and events, shot requests, reports and the solver's result per shot, and the
attachments a replay needs (DBCs, bat/ball/machine TOML, PLC configuration).
"""

from __future__ import annotations

import errno
import json
import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import can
import numpy as np

from plc.atomicfile import open_replacing
from plc.config import dumps as plc_dumps
from plc.events import Kind, Level
from plc.fieldbus import database
from plc.packing import layout
from solver.catalogue import resolve
from solver.errors import ModelError
from solver.fields import safe_name

from ..config.machine import MachineConfig, resolve_machine
from ..log.topics import LogExistsError
from ..log.writer import SessionLog
from ..units import MPH_PER_MPS, MPS_PER_MPH

NAME_ATTEMPTS = 100  # log names tried when others take them first (sessions in one folder)
JOINT_EVERY = 5  # one JointStates per 5 angle frames (250 Hz): plenty to plot a swing
DLC_MAX = 8  # a classic CAN frame's payload: what SessionLog.can_batch's rows hold
# Runs shorter than this go frame by frame: building a batch's arrays costs more than it
# saves for a few frames. A session's frames reach the log in runs of the log's room
# (SessionLog.room, up to PENDING_FRAMES), or the shorter rest before a shot's flush.
BATCH_MIN = 64


class SessionRecorder:
    """A session's log: frames in, derived records alongside; a context manager."""

    def __init__(self, path: Path, metadata: dict[str, str],
                 attachments: dict[str, bytes], start_ns: int | None = None) -> None:
        """Open the log at path; start_ns: the session's wall-clock start (None: now)."""
        self.path = path
        self.log = SessionLog(path, metadata, attachments, start_ns=start_ns)
        db = database()
        self._angle_id = db.get_message_by_name("AngleSamples").frame_id
        self._torque_id = db.get_message_by_name("TorqueSamples").frame_id
        self._angle_msg = layout("AngleSamples")  # FrameLayout: cantools' values, faster
        self._torque_msg = layout("TorqueSamples")
        self._torque = 0.0
        self._torque_data: bytes | None = None
        self._angle_frames = 0
        self._last_angle: tuple[int, float] | None = None
        self._session: Any = None
        self._events = 0
        self._notes = 0
        self._operator = 0
        # (t_ns, frame, sender) handed over by can_frames and not logged yet (the rest of a
        # batch an interrupt cut short): logged before any other record
        self._queued: list[tuple[int, can.Message, str]] = []

    def attach_session(self, session: Any) -> None:
        """Follow this session's PLC events (logged once a step, after its frames); take its
        frames in batches (can_frames) when its frame hook is this recorder's can_frame."""
        if self._session is not session:
            self._session = session
            session.after_step.append(self.events)
            if session.on_frame == self.can_frame and hasattr(session, "on_frames"):
                session.on_frames = self.can_frames

    def can_frames(self, frames: list[tuple[int, can.Message, str]]) -> None:
        """Log frames (t_ns, frame, sender) in order, as can_frame each would (and what
        follows from them): the joint states at once, the frames kept and handed to the log
        in one can_batch when the log would write them out (its `room`), or before the log
        flushes. The log writes frames only when it drains them, after the records that
        came before: a frame handed over late lands where one handed over at once does."""
        queued = self._queued
        angle_id, angle_len = self._angle_id, self._angle_msg.length
        torque_id, torque_len = self._torque_id, self._torque_msg.length
        room = self._room()
        if len(queued) + len(frames) < room:  # no drain among them (most steps): kept at once
            queued += frames
            room = 1 << 62
        for item in frames:
            t_ns, msg, _ = item
            if room < 1 << 62:
                queued.append(item)
                if len(queued) >= room:  # the log drains at this frame: hand it over first
                    self._write_queued()
                    queued, room = self._queued, self._room()
            fid = msg.arbitration_id
            if fid == torque_id:
                if len(msg.data) >= torque_len:
                    self._torque_data = msg.data
            elif fid == angle_id and len(msg.data) >= angle_len:
                self._angle_frames += 1
                if self._angle_frames % JOINT_EVERY == 0:
                    self._joint(t_ns, msg.data)

    def _room(self) -> int:
        """Frames the log takes before it drains (writes out) the frames it holds."""
        return max(1, getattr(self.log, "room", 1))

    def _write_queued(self) -> None:
        """Hand the frames kept by can_frames to the log (their joint states are out)."""
        queued = self._queued
        if not queued:
            return
        self._queued = []
        self._write_run(queued, getattr(self.log, "can_batch", None))

    def _write_run(self, run: list[tuple[int, can.Message, str]], batch: Any) -> None:
        """Frames to the log: one can_batch call, or can_frame each (no can_batch, or a frame
        its rows cannot hold: an extended identifier, a payload longer than 8 bytes)."""
        n = len(run)
        if batch is not None and n >= BATCH_MIN:
            times, msgs, senders = zip(*run, strict=True)  # a pass a column, not a genexpr
            payloads = [m.data for m in msgs]
            lengths = list(map(len, payloads))
            if max(lengths) <= DLC_MAX and not any([m.is_extended_id for m in msgs]):
                # a payload padded as it is (bytes or bytearray: both ljust, join takes both)
                batch(np.array(times, np.int64),
                      np.array([m.arbitration_id for m in msgs], np.uint32),
                      np.frombuffer(b"".join([d.ljust(DLC_MAX, b"\0") for d in payloads]),
                                    np.uint8).reshape(n, DLC_MAX),
                      np.array(lengths, np.uint8), list(senders))
                return
        for t_ns, msg, sender in run:
            self.log.can_frame(t_ns, msg, sender)

    def can_frame(self, t_ns: int, msg: can.Message, sender: str) -> None:
        """Log one frame (and what follows from it)."""
        self._write_queued()
        self.log.can_frame(t_ns, msg, sender)
        # A payload shorter than its frame is logged raw only (it does not decode).
        if msg.arbitration_id == self._torque_id:
            if len(msg.data) >= self._torque_msg.length:
                self._torque_data = msg.data  # decoded only when a joint state goes out
        elif msg.arbitration_id == self._angle_id and len(msg.data) >= self._angle_msg.length:
            self._angle_frames += 1
            if self._angle_frames % JOINT_EVERY == 0:
                self._joint(t_ns, msg.data)

    def _joint(self, t_ns: int, angle_data: bytes | bytearray) -> None:
        """The bat's joint state from an angle frame and the latest torque frame."""
        if self._torque_data is not None:
            self._torque = float(_signal(self._torque_msg, "Torque3", self._torque_data))
        a = math.radians(float(_signal(self._angle_msg, "Angle3", angle_data)))
        w = 0.0
        if self._last_angle is not None and t_ns > self._last_angle[0]:
            w = (a - self._last_angle[1]) / ((t_ns - self._last_angle[0]) * 1e-9)
        self._last_angle = (t_ns, a)
        self.log.bat_state(t_ns, a, w, self._torque)

    def events(self, t_ns: int) -> None:
        """Log what happened since the last step: PLC events, fault and operator notes."""
        s = self._session
        if self.log.closed:
            return  # the recorder was closed before its session
        # The frames kept stay kept: the log writes these records before any frame it holds
        # Each counter moves on before its record is written: an interrupted call leaves
        # nothing to write twice.
        while self._notes < len(s.faults.notes):
            t_ev, text = s.faults.notes[self._notes]
            self._notes += 1
            self.log.plc_event(t_ev, text, Level.WARNING, name="fault")
        while self._operator < len(s.notes):
            t_ev, text = s.notes[self._operator]
            self._operator += 1
            self.log.plc_event(t_ev, text, Level.INFO, name="operator")
        while self._events < len(s.program.events):
            event = s.program.events[self._events]
            self._events += 1
            self.log.plc_event(event.t_ns, event.text, event.level)
            if event.kind is Kind.STATE:
                self.log.plc_state(event.t_ns, event.fields["dst"].name, s.program.fault.name)

    def shot(self, session: Any, outcome: Any) -> None:
        """Log one finished shot (request, report, solver) and flush its chunk."""
        self._write_queued()
        d = outcome.as_dict()
        self.log.shot_request(outcome.start_ns, {"shot": outcome.shot_id,
                                                 "location_mm": outcome.plan.location_mm,
                                                 "swing_speed_mps": outcome.plan.swing_mps,
                                                 "pitch_speed_mps": outcome.plan.pitch_mps})
        self.log.shot_report(outcome.end_ns, d)
        hit = outcome.hit
        if hit is not None and hit.result is not None:
            r = hit.result
            self.log.solver_result(hit.contact.t_ns, r.as_dict(), r.t_s, r.force_N,
                                   r.pivot_reaction_N)
        self.log.flush()

    def summary(self, session: Any, result: dict[str, Any]) -> None:
        """The session's summary as a last PLC-log line (the metadata is written first)."""
        self._write_queued()
        self.log.plc_event(session.t_ns, "session summary: " + json.dumps(
            result["summary"], default=float), 2, name="session")

    def __enter__(self) -> SessionRecorder:
        return self

    def __exit__(self, *exc: Any) -> Any:
        # The log marks an interrupted session and keeps its flushed shots (and the frames
        # handed over, unless the log is gone already).
        try:
            if not self.log.closed:
                self._write_queued()
        except BaseException as err:
            self.log.__exit__(type(err), err, err.__traceback__)  # marked, then raised
            raise
        return self.log.__exit__(*exc)


def _signal(lay: Any, name: str, data: bytes | bytearray) -> float:
    """One signal's physical value from a payload at least the frame's length: unpacked
    from the frame's word (FrameLayout.unpacker: what decode() gives, without the dict of
    every signal), or decoded where the layout has no unpacker."""
    if not lay.fast:
        return lay.decode(data)[name]
    word = int.from_bytes(data if len(data) == lay.length else data[:lay.length], "little")
    return lay.unpacker((name,))(word)[0]


def make_log_dir(log_dir: Path) -> None:
    """Make the log folder (and its parents), or one ModelError line saying why not."""
    try:
        log_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:  # a file or device of that name, /proc, a name too long
        raise ModelError(f"--log '{log_dir}': cannot make the folder "
                         f"({exc.strerror or exc})") from exc


def check_log_dir(log_dir: Path) -> None:
    """Refuse a log folder that could not be made or written (ModelError), leaving nothing
    behind: the path, or its nearest existing parent, must be a folder a folder can be made
    in (tried: permissions say little to root, or in /proc), and each missing name short
    enough for the file system."""
    try:
        where, missing = log_dir, []
        while not os.path.lexists(where) and where != where.parent:
            missing.append(where.name)
            where = where.parent
        if not where.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, f"{where} is not a folder")
        longest = os.pathconf(where, "PC_NAME_MAX")
        if any(len(os.fsencode(name)) > longest for name in missing):
            raise OSError(errno.ENAMETOOLONG, os.strerror(errno.ENAMETOOLONG))
        os.rmdir(tempfile.mkdtemp(prefix=".batrig-probe-", dir=where))
    except OSError as exc:  # a name too long, a file or device where a folder must be
        raise ModelError(f"--log '{log_dir}': cannot make the folder "
                         f"({exc.strerror or exc})") from exc


def log_path(log_dir: Path, metadata: dict[str, str]) -> Path:
    """A new file name in log_dir: session-<bat>-seed<N>[-k].mcap (the bat's name or
    identity made one short path component, whoever built the metadata)."""
    make_log_dir(log_dir)
    who = safe_name(metadata.get("bat_id") or metadata["bat"])
    stem = f"session-{who}-seed{safe_name(str(metadata['seed']))}"
    path = log_dir / f"{stem}.mcap"
    k = 2
    while path.exists() or path.with_suffix(".mcap.part").exists():
        path = log_dir / f"{stem}-{k}.mcap"
        k += 1
    return path


def open_session_log(log_dir: Path, metadata: dict[str, str], bat: Any, ball: Any,
                     machine: MachineConfig, cfg: Any,
                     start_ns: int | None = None) -> SessionRecorder:
    """The recorder for a new session, with its attachments; start_ns: the session's
    wall-clock start, ns since 1970 (None: now)."""
    def read(kind: str, name: str) -> bytes:
        return resolve(kind, name).read_bytes()

    attachments = {
        f"bat/{bat.name}.toml": _source(lambda: read("bats", metadata["bat"])),
        f"ball/{ball.name}.toml": _source(lambda: read("balls", metadata["ball"])),
        f"machine/{machine.name}.toml": _source(
            lambda: resolve_machine(metadata["machine"]).read_bytes()),
        "plc/config.toml": plc_dumps(cfg).encode(),
        "plc/calibration_state.json": json.dumps({"correction_ns": 0}).encode(),
    }
    # log_path picks a free name; another session may take it before this one opens it
    # (the open is exclusive), so the next free name is tried.
    for _ in range(NAME_ATTEMPTS - 1):
        try:
            return SessionRecorder(log_path(log_dir, metadata), metadata, attachments,
                                   start_ns)
        except LogExistsError:
            continue
    return SessionRecorder(log_path(log_dir, metadata), metadata, attachments, start_ns)


def _source(read: Any) -> bytes:
    try:
        return read()
    except Exception:  # noqa: BLE001 - a derived bat has no file of its own; note it
        return b"# no source file (built in code)\n"


def plot_title(meta: Mapping[str, str]) -> str:
    """The session PNG's title from the log's `session` metadata: bat, ball, speeds,
    locations (mm), protocol and seed."""
    return (f"{meta.get('bat', '?')} bat, {meta.get('ball', '?')} ball: swing "
            f"{meta.get('swing_speed_mps', '?')} m/s, pitch {meta.get('pitch_speed_mps', '?')} "
            f"m/s\nat {meta.get('locations_mm', '?').replace(',', ', ')} mm "
            f"({meta.get('protocol', 'sweep')}, seed {meta.get('seed', '?')})")


def plot_hit_speeds(log: Path, shots: list[dict[str, Any]], title: str = "") -> Path | None:
    """A PNG of hit speed vs location (measured and the solver's) next to the log, titled
    with the session's conditions (see plot_title)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = [s for s in shots if s["hit_speed_mps"]]
    if not pts:
        return None
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    ax.plot([s["measured_location_mm"] or s["location_mm"] for s in pts],
            [s["hit_speed_mps"] for s in pts], "o", label="measured (light gates)")
    true = [s for s in pts if s["true_hit_speed_mps"]]
    ax.plot([s["true_location_mm"] for s in true], [s["true_hit_speed_mps"] for s in true],
            "x", label="solver (at the bat)")
    ax.set_xlabel("impact location, mm from the knob")
    ax.set_ylabel("hit-ball speed, m/s")
    right = ax.secondary_yaxis("right", functions=(lambda v: v * MPH_PER_MPS,
                                                          lambda v: v * MPS_PER_MPH))
    right.set_ylabel("mph")
    ax.grid(True, alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    out = log.with_suffix(".png")
    try:
        with open_replacing(out, "wb", error=ModelError) as fh:
            fig.savefig(fh, format="png")
    finally:
        plt.close(fig)
    return out
