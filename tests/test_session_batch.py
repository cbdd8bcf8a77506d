"""The lockstep session's batch paths give what the frame-by-frame paths give: the bus's
send_batch/recv_batch, the PLC runtime's drain through recv_batch, and the recorder's runs
of frames through a log's `can_batch` (the same file, byte for byte)."""

from __future__ import annotations

import random
import uuid
from pathlib import Path

import can
import numpy as np
import pytest

import machine.rig.lockstep_bus  # noqa: F401 - registers the interface
from machine.config.machine import load_machine
from machine.log import writer as writer_mod
from machine.log.writer import SessionLog
from machine.session import recorder as recorder_mod
from machine.session.calibrate import calibrate, plc_config
from machine.session.recorder import SessionRecorder, open_session_log
from machine.session.session import Session, ShotPlan
from plc.packing import layout
from plc.runtime import ScanRuntime
from plc.sequence import ShotSequence
from solver.ball import load_ball
from solver.bat import load_bat

from .log_helpers import ATTACHMENTS, METADATA, START_NS
from .test_rig_lockstep_bus import FILTERS, _frames

BAT = load_bat("ash")
BALL = load_ball("traditional")


def test_send_batch_delivers_what_send_does() -> None:
    channel = f"test-{uuid.uuid4()}"
    one = can.Bus(interface="lockstep", channel=channel)
    many = can.Bus(interface="lockstep", channel=channel)
    buses = [can.Bus(interface="lockstep", channel=channel, can_filters=f)
             for f in [None, *FILTERS]]
    try:
        sent = _frames(600)
        for m in sent[:300]:
            one.send(m)
        many.send_batch(sent[300:])
        many.send_batch([])
        for bus in buses:
            want = [m for m in sent if bus._matches_filters(m)]
            got = bus.recv_batch(7) + bus.recv_batch()  # the oldest 7, then the rest
            assert got == want and bus.recv(0.0) is None and bus.recv_batch() == []
        assert one.recv_batch() == sent[300:] and many.recv_batch() == sent[:300]
    finally:
        for b in (one, many, *buses):
            b.shutdown()
    with pytest.raises(can.CanOperationError):
        many.send_batch([])


class _RecvOnly(can.BusABC):
    """A bus that offers only BusABC's recv (the runtime's path without a batch)."""

    def __init__(self, inner: can.BusABC) -> None:
        self.inner = inner
        super().__init__(channel=None)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        return self.inner.recv(timeout=0.0), False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.inner.send(msg)


@pytest.mark.parametrize("most", [3, 10_000])
def test_runtime_drains_the_same_frames_either_way(most: int) -> None:
    # error and remote frames are dropped by both drains, and a scan takes at most `most`
    channel = f"test-{uuid.uuid4()}"
    rng = random.Random(3)
    sent = _frames(40)
    for m in sent:
        m.is_error_frame = rng.random() < 0.2
        m.is_remote_frame = not m.is_error_frame and rng.random() < 0.2
    sender = can.Bus(interface="lockstep", channel=channel)
    a = can.Bus(interface="lockstep", channel=channel)
    b = can.Bus(interface="lockstep", channel=channel)
    cfg = plc_config(calibrate(load_machine(), BAT), load_machine(), BAT)
    plain = _RecvOnly(b)
    try:
        batched = ScanRuntime(a, ShotSequence(cfg), max_frames_per_scan=most)
        looped = ScanRuntime(plain, ShotSequence(cfg), max_frames_per_scan=most)
        assert batched._recv_batch is not None and looped._recv_batch is None
        sender.send_batch(sent)
        while True:
            got, want = batched._drain(), looped._drain()
            assert got == want and len(got) <= most
            if not got:
                break
    finally:
        for bus in (sender, a, b, plain):
            bus.shutdown()


class BatchLog(SessionLog):
    """SessionLog with can_batch as its contract says: n can_frame calls in order."""

    calls: list[int] = []

    def can_batch(self, t_ns: np.ndarray, frame_id: np.ndarray, data: np.ndarray,
                  dlc: np.ndarray, senders: list[str]) -> None:
        assert t_ns.dtype == np.int64 and frame_id.dtype == np.uint32
        assert data.dtype == np.uint8 and data.shape == (t_ns.shape[0], 8)
        assert dlc.dtype == np.uint8 and len(senders) == t_ns.shape[0]
        BatchLog.calls.append(t_ns.shape[0])
        for t, fid, row, n, sender in zip(t_ns.tolist(), frame_id.tolist(), data, dlc.tolist(),
                                         senders, strict=True):
            assert not row[n:].any()  # zero padded
            self.can_frame(t, can.Message(arbitration_id=fid, is_extended_id=False,
                                          data=bytes(row[:n])), sender)


def _logged_session(log_dir: Path, batched: bool = True) -> bytes:
    machine = load_machine()
    cfg = plc_config(calibrate(machine, BAT), machine, BAT)
    meta = {"bat": "ash", "ball": "traditional", "machine": "default", "seed": "0"}
    rec = open_session_log(log_dir, meta, BAT, BALL, machine, cfg, start_ns=START_NS)
    with rec, Session(machine, BAT, BALL, cfg, seed=0, on_frame=rec.can_frame) as s:
        rec.attach_session(s)
        assert s.on_frames == rec.can_frames
        if not batched:
            s.on_frames = None  # every frame through rec.can_frame, one call each
        rec.shot(s, s.shot(1, ShotPlan(700.0, 22.0, 27.0)))
        s.run_until(lambda: False, 300_000_000)  # frames after the shot: logged at close
    return rec.path.read_bytes()


def test_runs_through_can_batch_write_the_file_frame_by_frame_calls_write(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    plain = _logged_session(tmp_path / "plain", batched=False)
    BatchLog.calls.clear()
    monkeypatch.setattr(recorder_mod, "SessionLog", BatchLog)
    batched = _logged_session(tmp_path / "batched")
    # The recorder keeps a session's frames and hands them over where the log would drain
    # them (every PENDING_FRAMES, and at the shot's flush), the joint states and PLC events
    # written as they come: a few large batches carry every frame, and the file is the one
    # can_frame a frame writes
    assert BatchLog.calls and max(BatchLog.calls) == writer_mod.PENDING_FRAMES
    assert sum(BatchLog.calls) > 10_000
    assert batched == plain


def _recorded(path: Path, batches: list[list[tuple[int, can.Message, str]]] | None,
              frames: list[tuple[int, can.Message, str]]) -> bytes:
    """A recorder's log of these frames: can_frame each (batches None), or can_frames of
    each batch."""
    rec = SessionRecorder(path, METADATA, ATTACHMENTS, start_ns=START_NS)
    with rec:
        if batches is None:
            for t_ns, msg, sender in frames:
                rec.can_frame(t_ns, msg, sender)
        else:
            for batch in batches:
                rec.can_frames(batch)
    return path.read_bytes()


def test_joint_states_land_where_frame_by_frame_puts_them(tmp_path: Path) -> None:
    # every frame an angle frame: a joint state every JOINT_EVERY of them, so one comes
    # from the frame at which the log drains (PENDING_FRAMES * 5 is a multiple of both):
    # it goes after that drain, as can_frame puts it, not before
    n = writer_mod.PENDING_FRAMES * recorder_mod.JOINT_EVERY + 7
    angle = layout("AngleSamples")
    data = angle.encode({s.name: 0 for s in angle.definition.signals})
    frames = [(800_000 * i, can.Message(timestamp=8e-4 * i, arbitration_id=angle.frame_id,
                                        is_extended_id=False, data=data), "ANGLE")
              for i in range(n)]
    sizes = random.Random(5).choices([1, 3, 4, 9], k=n)
    batches, at = [], 0
    for size in sizes:
        if at >= n:
            break
        batches.append(frames[at:at + size])
        at += size
    plain = _recorded(tmp_path / "plain.mcap", None, frames)
    assert _recorded(tmp_path / "batched.mcap", batches, frames) == plain
