"""The session log: one MCAP file per session, written as the session runs.

    with SessionLog(path, metadata, attachments) as log:
        log.can_frame(t_ns, msg, "TORQUE")
        ...
        log.shot_report(t_ns, report)
        log.flush()                      # at the end of every shot

All times are session nanoseconds (log time = publish time). Chunks are zstd-compressed,
with CRCs (chunks, attachments, summary, and the whole data section: a reader finds any
changed byte), message/chunk/attachment/metadata indexes and a summary.

What a file on disk means:

- `NAME.mcap.part` is being written (or its writer was killed hard: `batrig log info`
  still reads every chunk flushed before, i.e. every completed shot).
- `NAME.mcap` is finished: summary, indexes, footer. It was either closed cleanly, or the
  session stopped on an exception or Ctrl-C inside the `with`; then it also holds an
  `interrupted` metadata record (reason, time, shots) and a `foxglove.Log` line saying so,
  keeps every flushed shot and the shot in progress, and `log info` reports
  `complete: false, interrupted: true`. Only a clean close makes `complete: true`.
- A session refused at start leaves no file: the caller validates before opening, and a
  user error (`BatrigError`, `PlcError`) raised inside the `with` before the first shot
  report removes the partial file (as `discard()` does) instead of keeping it.
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO

import can
import numpy as np
from mcap.writer import CompressionType, IndexType, Writer

from plc.atomicfile import check_replaceable, commit
from plc.errors import PlcError
from plc.fieldbus import HOST_DBC_NAME, database, dbc_path, host_dbc_path
from solver.errors import BatrigError

from . import topics as lt
from .frames import NS_PER_S, FrameCodec, FrameEncoder, stamp
from .sink import MessageSink, sigint_deferred

CHUNK_SIZE = 4 * 1024 * 1024  # bytes; a shot (~1 s of bus) fits in one chunk
PENDING_FRAMES = 8192  # frames kept before their signals are decoded, if no flush() came
_JOINT = b'{"timestamp":{"sec":%d,"nsec":%d},"joints":[{"name":"bat"'


class SessionLog:
    """Context manager writing one session's MCAP log; `close()` is idempotent."""

    def __init__(self, path: Path, metadata: Mapping[str, str],
                 attachments: Mapping[str, bytes], *, overwrite: bool = False,
                 fast: bool = True) -> None:
        """Open `path.with_suffix('.mcap.part')`; write header, `session` metadata, attachments.

        :param metadata: the session's configuration (strings to strings).
        :param attachments: file name -> bytes (DBC files, bat/ball/machine TOML, PLC
            configuration and calibration). The two DBC files are added if not given.
        :param overwrite: replace an existing log at `path` on close (default: refuse).
        :param fast: the sink's hot path (False: mcap's public `add_message`, the same
            bytes about 4x slower; tests and the benchmark compare the two).
        :raises LogError: `path` exists (and not `overwrite`) or cannot be written.
        """
        self.path = Path(path)
        self.part_path = self.path.with_suffix(".mcap.part")
        bad = [k for k, v in metadata.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise ValueError(f"metadata must map strings to strings; not {bad[0]!r}")
        if not overwrite and self.path.exists():
            raise lt.LogError(f"log {self.path} already exists: choose another name")
        try:
            check_replaceable(self.path)
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file: BinaryIO = open(self.part_path, "wb")  # closed by close() or discard()
        except OSError as exc:
            raise lt.LogError(f"cannot write log {self.part_path}: {exc.strerror}") from exc
        self._closed = False
        self._writer = Writer(self._file, chunk_size=CHUNK_SIZE,
                              compression=CompressionType.ZSTD, index_types=IndexType.ALL,
                              enable_crcs=True, enable_data_crcs=True)
        self._sink = MessageSink(self._writer, fast=fast)
        self._add = self._sink.add
        self._codec = FrameCodec(database())
        self._frames: dict[tuple[int, bool, str], tuple[FrameEncoder, bool]] = {}
        self._raw: list[tuple[int, FrameEncoder, bytes]] = []  # frames not written yet
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._seq = 0
        self.shots = 0  # shot reports logged
        self.last_t_ns = 0
        try:
            self._start(dict(metadata), dict(attachments))
        except BaseException:
            self.discard()
            raise

    def _start(self, metadata: dict[str, str], attachments: dict[str, bytes]) -> None:
        self._writer.start(profile=lt.PROFILE, library=lt.LOG_FORMAT)
        self._writer.add_metadata(lt.SESSION_METADATA, metadata)
        for name, path in ((dbc_path().name, dbc_path()), (HOST_DBC_NAME, host_dbc_path())):
            if name not in attachments:
                attachments[name] = path.read_bytes()
        for name, data in attachments.items():
            if not isinstance(data, bytes | bytearray):
                raise ValueError(f"attachment {name!r} must be bytes, not {type(data).__name__}")
            self._writer.add_attachment(create_time=0, log_time=0, name=name,
                                        media_type=lt.media_type(name), data=bytes(data))
        self._frames_cid = self._channel(lt.CAN_FRAMES, lt.FRAME_JSONSCHEMA)
        self._file.flush()

    @property
    def fast(self) -> bool:
        """True when messages go through the sink's hot path, False on `add_message`."""
        return self._sink.fast

    # -- lifecycle ---------------------------------------------------------------------

    def __enter__(self) -> SessionLog:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc is None:
            self.close()
        elif isinstance(exc, BatrigError | PlcError) and self.shots == 0:
            self.discard()  # refused before any shot: leave nothing behind
        else:
            self.close(interrupted=exc)

    def close(self, interrupted: BaseException | None = None) -> None:
        """Finish the file (summary, footer) and rename it to `path`; idempotent.

        :param interrupted: the exception that stopped the session, if any; it is written
            as the `interrupted` metadata record and a log line.
        """
        if self._closed:
            return
        self._closed = True
        with sigint_deferred():
            if interrupted is not None:
                self._sink.repair()
            self._drain()
            if interrupted is not None:
                self._mark_interrupted(interrupted)
            self._add = _refuse
            try:
                self._writer.finish()
                self._file.close()
                commit(self.part_path, self.path)
            except OSError as exc:
                raise lt.LogError(f"cannot finish log {self.part_path}: {exc.strerror}") from exc

    def discard(self) -> None:
        """Abandon the log: close without finishing and remove the file; idempotent.

        Removes the `.part` file, or the finished file when called after `close()`.
        """
        was_open = not self._closed
        self._closed = True
        self._add = _refuse
        if not self._file.closed:
            self._file.close()
        target = self.part_path if was_open else self.path
        with contextlib.suppress(FileNotFoundError):
            target.unlink()

    def flush(self) -> None:
        """End the current chunk and write it out: call at the end of every shot."""
        if self._closed:
            raise ValueError(f"log {self.path} is closed")
        with sigint_deferred():
            self._drain()
            self._writer.flush()

    @property
    def closed(self) -> bool:
        """True once `close()` or `discard()` ran."""
        return self._closed

    @property
    def decode_errors(self) -> int:
        """CAN frames logged raw only: their payload did not decode with the DBC."""
        return self._codec.decode_errors

    # -- records -----------------------------------------------------------------------

    def can_frame(self, t_ns: int, msg: can.Message, sender: str) -> None:
        """Log one CAN frame raw on /can/frames and its signals on /can/<FrameName>."""
        if self._closed:
            _refuse()
        key = (msg.arbitration_id, msg.is_extended_id, sender)
        entry = self._frames.get(key)
        if entry is None:
            entry = self._frame_type(key)
        enc, decodes = entry
        data = bytes(msg.data)
        # Kept, then written in bulk by _drain() (~3600 a second): raw in arrival order
        # with consecutive sequence numbers, signals decoded per frame type.
        self._raw.append((t_ns, enc, data))
        self.last_t_ns = t_ns
        if decodes:
            enc.pending.append((t_ns, data))
        if len(self._raw) >= PENDING_FRAMES:
            with sigint_deferred():
                self._drain()

    def bat_state(self, t_ns: int, angle_rad: float, omega_rad_s: float,
                  torque_nm: float) -> None:
        """The bat's joint as `foxglove.JointStates` (position rad, velocity rad/s, effort N.m)."""
        joint: dict[str, Any] = {"name": "bat"}
        for key, value in (("position", angle_rad), ("velocity", omega_rad_s),
                           ("effort", torque_nm)):
            if math.isfinite(value):
                joint[key] = float(value)
        cid = self._channels.get(lt.BAT_JOINT)
        if cid is None or type(t_ns) is not int:
            self._json(lt.BAT_JOINT, lt.JOINT_STATES_JSONSCHEMA, t_ns, {"joints": [joint]},
                       lt.JOINT_UNITS)
            return
        # 250 a second: what _json gives (json.dumps writes floats as repr), without its
        # generic walk through the message
        data = [_JOINT % divmod(t_ns, NS_PER_S)]
        data += [b',"%s":%s' % (key.encode(), repr(v).encode()) for key, v in joint.items()
                 if key != "name"]
        self._add(cid, t_ns, b"".join(data) + b"}]}", 0)
        self.last_t_ns = max(self.last_t_ns, t_ns)

    def plc_event(self, t_ns: int, text: str, level: int = lt.INFO, name: str = "plc") -> None:
        """A line of the PLC's log as `foxglove.Log` (a plc.events.Level, DEBUG .. FATAL)."""
        if level not in range(6):
            raise ValueError(f"log level {level!r} is not allowed: use 0..5")
        self._json(lt.PLC_LOG, lt.LOG_JSONSCHEMA, t_ns,
                   {"level": int(level), "message": text, "name": name, "file": "", "line": 0})

    def plc_state(self, t_ns: int, state: str, fault: str) -> None:
        """A change of the PLC's sequence state or fault."""
        self._json(lt.PLC_STATE, lt.PLC_STATE_JSONSCHEMA, t_ns, {"state": state, "fault": fault})

    def shot_request(self, t_ns: int, request: Mapping[str, Any]) -> None:
        """A shot the host asked for (JSON-able values; NaN and infinities left out)."""
        self._json(lt.HOST_REQUEST, lt.REQUEST_JSONSCHEMA, t_ns, request)

    def shot_report(self, t_ns: int, report: Mapping[str, Any]) -> None:
        """The PLC's report of one shot as the host collected it; counts the shot."""
        self._json(lt.HOST_REPORT, lt.REPORT_JSONSCHEMA, t_ns, report)
        self.shots += 1

    def solver_result(self, t_ns: int, result: Mapping[str, Any], t_s: Any, force_N: Any,  # noqa: N803
                      pivot_reaction_N: Any) -> None:  # noqa: N803
        """The solver's result of one impact with its histories (s, N, N; equal lengths)."""
        series = {k: np.asarray(v, dtype=float).ravel() for k, v in
                  (("t_s", t_s), ("force_N", force_N), ("pivot_reaction_N", pivot_reaction_N))}
        if len({a.size for a in series.values()}) != 1:
            sizes = {k: a.size for k, a in series.items()}
            raise ValueError(f"solver histories must have equal lengths, not {sizes}")
        body = dict(result) | {k: [x if math.isfinite(x) else None for x in a.tolist()]
                               for k, a in series.items()}
        self._json(lt.SOLVER_IMPACT, lt.IMPACT_JSONSCHEMA, t_ns, body)

    # -- internals ---------------------------------------------------------------------

    def _frame_type(self, key: tuple[int, bool, str]) -> tuple[FrameEncoder, bool]:
        enc = self._codec.encoder(*key)
        entry = self._frames[key] = (enc, enc.decodes)
        return entry

    def _drain(self) -> None:
        """Write the frames kept since the last drain: raw, then their decoded signals."""
        raw, self._raw = self._raw, []
        if raw:
            self._bulk(self._frames_cid, [(t, enc.raw(t, d)) for t, enc, d in raw], self._seq)
            self._seq = (self._seq + len(raw)) & 0xFFFFFFFF
        for enc in self._codec.encoders.values():
            if not enc.pending:
                continue
            ft = enc.frame_type
            decoded = enc.drain()
            if ft.topic is None or ft.schema is None or not decoded:
                continue
            self._bulk(self._channel(ft.topic, ft.schema, ft.units), decoded)

    def _bulk(self, cid: int, messages: list[tuple[int, bytes]],
              sequence: int | None = None) -> None:
        """Add messages to one channel in order (sequence numbers from `sequence`, or 0)."""
        if self._add is self._sink.add:
            self._sink.add_many(cid, messages, sequence)
        else:  # closed: _add refuses
            for k, (t_ns, data) in enumerate(messages):
                self._add(cid, t_ns, data, 0 if sequence is None else (sequence + k) & 0xFFFFFFFF)

    def _channel(self, topic: str, schema: dict[str, Any],
                 units: Mapping[str, str] | None = None) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            name = schema["title"]
            sid = self._schemas.get(name)
            if sid is None:
                sid = self._schemas[name] = self._writer.register_schema(
                    name=name, encoding=lt.JSON_SCHEMA_ENCODING, data=lt.schema_bytes(schema))
            meta = {lt.UNITS_KEY: json.dumps(dict(units), sort_keys=True)} if units else {}
            cid = self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding=lt.JSON_ENCODING, schema_id=sid, metadata=meta)
        return cid

    def _json(self, topic: str, schema: dict[str, Any], t_ns: int, body: Mapping[str, Any],
              units: Mapping[str, str] | None = None) -> None:
        cid = self._channels.get(topic) or self._channel(topic, schema, units)
        message = {"timestamp": stamp(t_ns)}
        message.update((k, v) for k, v in finite(dict(body)).items() if k != "timestamp")
        data = json.dumps(message, separators=(",", ":"), allow_nan=False).encode()
        self._add(cid, t_ns, data, 0)
        self.last_t_ns = max(self.last_t_ns, t_ns)

    def _mark_interrupted(self, exc: BaseException) -> None:
        reason = type(exc).__name__ + (f": {exc}" if str(exc) else "")
        self.plc_event(self.last_t_ns, f"session interrupted ({reason}) after "
                       f"{self.shots} shots", level=lt.WARNING, name="session")
        self._writer.add_metadata(lt.INTERRUPTED_METADATA, {
            "reason": reason, "t_ns": str(self.last_t_ns), "shots": str(self.shots)})


def finite(value: Any) -> Any:
    """JSON-ready copy: numpy to Python, NaN/inf fields left out (None inside lists)."""
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            v = finite(v)
            if v is not _ABSENT:
                out[str(k)] = v
        return out
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, list | tuple):
        return [None if (v := finite(x)) is _ABSENT else v for x in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return _ABSENT
    return value


_ABSENT = object()


def _refuse(*_args: Any) -> None:
    raise ValueError("the log is closed")
