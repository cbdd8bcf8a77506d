"""Synthetic sessions for the MCAP log tests: real DBC frames encoded with cantools."""

from __future__ import annotations

import json
import random
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader
from mcap.records import Message, MessageIndex
from mcap.stream_reader import StreamReader

from machine.log.read import log_info
from machine.log.topics import LogError
from machine.log.writer import SessionLog
from plc.fieldbus import database

SAMPLE_FRAMES = ("TorqueSamples", "AngleSamples")
FRAME_NS = 200_000  # one frame every 0.2 ms of session time
METADATA = {"bat": "ash", "ball": "traditional", "seed": "7"}
ATTACHMENTS = {"bat.toml": b'name = "ash"\n', "plc.toml": b"[timing]\nscan_ms = 1.0\n"}
# The wall-clock start of the synthetic sessions (2026-12-17T00:00:00Z): fixed, so a log
# is the same bytes every run; log times are this plus session time
START_NS = 1_797_465_600_000_000_000


@dataclass(frozen=True)
class Frame:
    """One synthetic frame: what the session would log, and the values encoded in it."""

    t_ns: int
    msg: can.Message
    sender: str
    values: dict[str, float]


def _value(sig: Any, rng: random.Random) -> float:
    """A physical value the signal can carry exactly (a raw step inside its range)."""
    lo = -(1 << (sig.length - 1)) if sig.is_signed else 0
    hi = (1 << (sig.length - 1)) - 1 if sig.is_signed else (1 << sig.length) - 1
    raw = rng.randint(lo, hi)
    return raw * sig.scale + sig.offset


def frames(n: int, seed: int = 1, t0_ns: int = 0) -> list[Frame]:
    """n frames, about 4 in 5 torque/angle samples, the rest any other DBC frame."""
    db = database()
    rng = random.Random(seed)
    others = [m for m in db.messages if m.name not in SAMPLE_FRAMES]
    out = []
    for i in range(n):
        pick = rng.random()
        if pick < 0.8:
            msg_def = db.get_message_by_name(SAMPLE_FRAMES[i % 2])
        else:
            msg_def = others[rng.randrange(len(others))]
        values = {s.name: _value(s, rng) for s in msg_def.signals}
        data = msg_def.encode(values, strict=False)
        t_ns = t0_ns + i * FRAME_NS
        msg = can.Message(timestamp=t_ns / 1e9, arbitration_id=msg_def.frame_id,
                          is_extended_id=False, data=data)
        out.append(Frame(t_ns, msg, msg_def.senders[0], values))
    return out


def write_session(path: Path, shots: int = 3, frames_per_shot: int = 400, seed: int = 1,
                  log: SessionLog | None = None, close: bool = True,
                  fast: bool = True) -> SessionLog:
    """A session log of `shots` shots: frames, bat state, PLC states, request, report."""
    log = log or SessionLog(path, METADATA, ATTACHMENTS, fast=fast, start_ns=START_NS)
    for shot in range(shots):
        write_shot(log, shot, frames_per_shot, seed)
    if close:
        log.close()
    return log


def write_shot(log: SessionLog, shot: int, n: int, seed: int, report: bool = True) -> None:
    """One shot's records; flushed at the end when `report`."""
    t0 = shot * n * FRAME_NS
    log.shot_request(t0, {"shot_id": shot, "location_mm": 700.0 + shot, "swing_speed_mps": 30.0})
    log.plc_state(t0, "PREPARE", "NONE")
    for i, f in enumerate(frames(n, seed + shot, t0)):
        log.can_frame(f.t_ns, f.msg, f.sender)
        if i % 10 == 0:
            log.bat_state(f.t_ns, 0.01 * i, 40.0, float("nan") if i == 0 else 12.5)
    t_end = t0 + n * FRAME_NS
    log.plc_event(t_end, f"shot {shot} fired")
    log.plc_state(t_end, "COMPLETE", "NONE")
    if report:
        log.solver_result(t_end, {"hit_speed_mps": 41.5, "hoop_freq_hz": None,
                                  "cor": float("nan")},
                          [0.0, 1e-4, 2e-4], [0.0, 5000.0, 0.0], [0.0, -120.0, float("inf")])
        log.shot_report(t_end, {"shot_id": shot, "valid": True, "hit_speed_mps": 41.4,
                                "timing_error_ms": float("nan")})
        log.flush()


def no_nan(text: bytes) -> Any:
    """json.loads that refuses NaN and infinities."""
    def refuse(token: str) -> None:
        raise ValueError(f"{token} in JSON")
    return json.loads(text, parse_constant=refuse)


def protobuf_class(schema: Any) -> Any:
    """The message class of a protobuf schema record, loaded as any protobuf reader does
    (the Foxglove app too): its FileDescriptorSet into a pool, the message by its name."""
    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def message_body(schema: Any, channel: Any, message: Any, classes: dict[int, Any]) -> Any:
    """A message as a dict, read with the mcap and protobuf libraries alone: JSON as it is
    (NaN refused), protobuf as its fields (bytes as bytes) after a timestamp of its log time."""
    if channel.message_encoding == "json":
        return no_nan(message.data)
    assert channel.message_encoding == "protobuf" and schema.encoding == "protobuf"
    cls = classes.get(schema.id) or classes.setdefault(schema.id, protobuf_class(schema))
    fields = {f.name: v for f, v in cls.FromString(message.data).ListFields()}
    return {"timestamp": {"sec": message.log_time // 10**9, "nsec": message.log_time % 10**9},
            **fields}


def scan_counts(path: Path) -> tuple[Counter[int], Counter[int]]:
    """Messages per channel and message-index entries per channel, record by record."""
    messages: Counter[int] = Counter()
    indexed: Counter[int] = Counter()
    with open(path, "rb") as f:
        for record in StreamReader(f, validate_crcs=True).records:
            if isinstance(record, Message):
                messages[record.channel_id] += 1
            elif isinstance(record, MessageIndex):
                indexed[record.channel_id] += len(record.records)
    return messages, indexed


def assert_consistent(path: Path) -> None:
    """The summary's statistics and the message indexes agree with the messages there."""
    messages, indexed = scan_counts(path)
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        stats = summary.statistics
        assert dict(stats.channel_message_counts) == {k: v for k, v in messages.items() if v}
        assert stats.message_count == sum(messages.values())
        assert indexed == messages
        seen = Counter(ch.id for _, ch, _ in reader.iter_messages(log_time_order=False))
        assert seen == messages


def wait_for_a_logged_shot(proc: Any, part: Path, timeout_s: float = 120.0) -> None:
    """Poll a running session's side file `part` until it holds one finished shot, the
    process `proc` ends, or timeout_s passes. The side file exists (empty, then a header
    alone) before its first chunk lands: not readable yet, which is not an error here."""
    deadline = time.time() + timeout_s
    while time.time() < deadline and proc.poll() is None:
        try:
            if part.exists() and log_info(part)["shots"] >= 1:
                return
        except LogError:
            pass
        time.sleep(0.2)
