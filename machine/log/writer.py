"""The session log: one MCAP file per session, written as the session runs.

    with SessionLog(path, metadata, attachments) as log:
        log.can_frame(t_ns, msg, "TORQUE")
        ...
        log.shot_report(t_ns, report)
        log.flush()                      # at the end of every shot

Times handed in are session nanoseconds; each message's log time (= publish time, and
its `timestamp` field) is the session's wall-clock start `start_ns` plus that, and the
start is in the `batrig` metadata record with the log's provenance (batrig's version, the
solver's source hash, the log-format version: machine/log/provenance.py). Each log starts
with the rig's URDF (`foxglove.RobotDescription` on /robot_description) and carries
batrig's Foxglove layout as an attachment (machine/log/foxglove.py). Chunks are zstd-compressed,
with CRCs (chunks, attachments, summary, and the whole data section: a reader finds any
changed byte), message/chunk/attachment/metadata indexes and a summary. CAN frames wait
and are written in bulk (machine/log/frames.py) at `flush()` or every PENDING_FRAMES
frames; `can_batch` hands over many frames at once and gives the same bytes as
`can_frame` one by one.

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

import base64
import contextlib
import itertools
import json
import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO

import can
import numpy as np
from mcap.writer import CompressionType, IndexType, Writer

from plc.atomicfile import check_replaceable, commit
from plc.errors import PlcError
from plc.fieldbus import database, dbc_path
from solver.errors import BatrigError

from ..units import NS_PER_S
from . import foxglove, proto, sealed
from . import topics as lt
from .frames import FrameCodec, padded, stamp
from .provenance import provenance
from .sink import MessageSink, sigint_deferred

CHUNK_SIZE = 4 * 1024 * 1024  # bytes; a shot (~1 s of bus) fits in one chunk
# Frames kept before they are written, if no flush() came: a drain's arrays (~150 bytes
# a frame) stay in the cache, and numpy's per-call cost is spread over enough frames.
PENDING_FRAMES = 2048
SMALL_BATCH = 16  # can_batch of up to this many frames goes frame by frame
# Latest start taken: frame times pass through int64 arrays, and start plus a year of
# session must fit there.
START_MAX_NS = 2**63 - 1 - 366 * 86400 * NS_PER_S
_JOINT = b'{"timestamp":{"sec":%d,"nsec":%d},"joints":[{"name":"bat"'


class SessionLog:
    """Context manager writing one session's MCAP log; `close()` is idempotent."""

    def __init__(self, path: Path, metadata: Mapping[str, str],
                 attachments: Mapping[str, bytes], *, overwrite: bool = False,
                 fast: bool = True, start_ns: int | None = None) -> None:
        """Open `path.with_suffix('.mcap.part')`; write header, `session` metadata, attachments.

        :param metadata: the session's configuration (strings to strings).
        :param attachments: file name -> bytes (DBC files, bat/ball/machine TOML, PLC
            configuration and calibration). The two DBC files are added if not given.
        :param overwrite: replace an existing log at `path` on close (default: refuse).
        :param fast: the sink's hot path (False: mcap's public `add_message`, the same
            bytes about 4x slower; tests and the benchmark compare the two).
        :param start_ns: the session's wall-clock start, ns since 1970 (None: now); a
            fixed start makes a lockstep session's log the same bytes every run.
        :raises LogError: `path` exists (and not `overwrite`) or cannot be written.
        :raises ValueError: `start_ns` is not a whole number of ns in 0..START_MAX_NS.
        """
        self.path = Path(path)
        self.part_path = self.path.with_suffix(".mcap.part")
        if start_ns is None:
            start_ns = time.time_ns()
        if type(start_ns) is not int or not 0 <= start_ns <= START_MAX_NS:
            raise ValueError(f"start_ns {start_ns!r} must be whole ns since 1970, 0 to "
                             f"{START_MAX_NS}")
        self.start_ns = start_ns
        bad = [k for k, v in metadata.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise ValueError(f"metadata must map strings to strings; not {bad[0]!r}")
        if not overwrite and self.path.exists():
            raise lt.LogExistsError(f"log {self.path} already exists: choose another name")
        self._overwrite = overwrite
        try:
            check_replaceable(self.path)
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # "xb": created here or not at all, so two sessions picking one name at the same
            # instant cannot both write it (the second is told, and picks the next name).
            self._file: BinaryIO = open(self.part_path, "wb" if overwrite else "xb")
        except FileExistsError as exc:
            raise lt.LogExistsError(f"log {self.part_path} is being written by another "
                                    "session: choose another name") from exc
        except OSError as exc:
            raise lt.LogError(f"cannot write log {self.part_path}: {exc.strerror}") from exc
        self._closed = False
        self._writer = Writer(self._file, chunk_size=CHUNK_SIZE,
                              compression=CompressionType.ZSTD, index_types=IndexType.ALL,
                              enable_crcs=True, enable_data_crcs=True)
        self._sink = MessageSink(self._writer, fast=fast)
        self._add = self._sink.add
        self._codec = FrameCodec(database())
        self._kinds = self._codec.index  # (id, extended, sender) -> kind
        # frames can_frame kept, not written yet: times, kinds, payloads (three lists of
        # atoms, not a tuple a frame: the garbage collector has nothing new to track)
        self._raw: tuple[list[int], list[int], list[bytes]] = ([], [], [])
        # frames not written yet, as arrays (t_ns, kind, data (n, width), dlc), in order
        # before those in _raw
        self._queue: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self._queued = 0  # frames in _queue
        self._room = PENDING_FRAMES  # frames _raw takes before a drain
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
        self._writer.add_metadata(lt.SESSION_METADATA, sealed.seal(lt.SESSION_METADATA, metadata))
        self._writer.add_metadata(lt.PROVENANCE_METADATA,
                                  sealed.seal(lt.PROVENANCE_METADATA, provenance(self.start_ns)))
        if dbc_path().name not in attachments:  # the one DBC that decodes every frame
            attachments[dbc_path().name] = dbc_path().read_bytes()
        if lt.LAYOUT_ATTACHMENT not in attachments:
            attachments[lt.LAYOUT_ATTACHMENT] = foxglove.layout_bytes()
        for name, data in attachments.items():
            if not isinstance(data, bytes | bytearray):
                raise ValueError(f"attachment {name!r} must be bytes, not {type(data).__name__}")
            self._writer.add_attachment(create_time=0, log_time=0, name=name,
                                        media_type=lt.media_type(name), data=bytes(data))
        self._frames_cid = self._register(lt.CAN_FRAMES, lt.FRAME_SCHEMA, proto.frame_schema())
        self.robot_description(foxglove.urdf_bytes())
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
                commit(self.part_path, self.path, exclusive=not self._overwrite)
            except FileExistsError as exc:
                # Another file took the name meanwhile: this log stays whole under .part.
                raise lt.LogExistsError(f"cannot finish log {self.part_path}: {self.path} was "
                                        "created meanwhile; this log is kept, complete, as "
                                        f"{self.part_path}") from exc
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
            # a full disk fails the close's flush: the file is abandoned all the same
            with contextlib.suppress(OSError):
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
    def room(self) -> int:
        """Frames this log takes (can_frame, can_batch) before it drains the ones it holds:
        until then no frame is in the file, and records written meanwhile go before them."""
        return self._room

    @property
    def decode_errors(self) -> int:
        """CAN frames logged raw only: their payload did not decode with the DBC."""
        return self._codec.decode_errors

    # -- records -----------------------------------------------------------------------

    def can_frame(self, t_ns: int, msg: can.Message, sender: str) -> None:
        """Log one CAN frame raw on /can/frames and its signals on /can/<FrameName>."""
        if self._closed:
            _refuse()
        kind = self._kinds.get((msg.arbitration_id, msg.is_extended_id, sender))
        if kind is None:
            kind = self._codec.kind(msg.arbitration_id, msg.is_extended_id, sender)
        # Kept, then written in bulk by _drain() (~4000 a second). Payload last: a Ctrl-C
        # between the appends leaves a frame without one, which _queue_raw drops
        times, kinds, payloads = self._raw
        times.append(t_ns)
        kinds.append(kind)
        payloads.append(bytes(msg.data))
        self.last_t_ns = t_ns
        if len(payloads) >= self._room:
            with sigint_deferred():
                self._drain()

    def can_batch(self, t_ns: np.ndarray, frame_id: np.ndarray, data: np.ndarray,
                  dlc: np.ndarray, senders: Sequence[str]) -> None:
        """Log n CAN frames at once: t_ns int64 (n,), frame_id uint32 (n,) standard ids, data uint8 (n, 8) zero-padded, dlc uint8 (n,), senders the n node names; the file is byte-identical to n can_frame calls in this order."""  # noqa: E501
        if self._closed:
            _refuse()
        n = len(senders)
        if not (type(t_ns) is np.ndarray and type(frame_id) is np.ndarray
                and type(data) is np.ndarray and type(dlc) is np.ndarray
                and t_ns.shape == frame_id.shape == dlc.shape == (n,) and data.shape == (n, 8)):
            t_ns, frame_id, data, dlc = _batch_arrays(t_ns, frame_id, data, dlc, senders)
            n = len(t_ns)
        if n <= SMALL_BATCH:
            self._few(t_ns, frame_id, data, dlc, senders)
            return
        _check_values(frame_id, dlc)
        t_ns, frame_id, dlc = (a.astype(np.int64, copy=False) for a in (t_ns, frame_id, dlc))
        data = np.where(np.arange(8) < dlc[:, None], data, 0).astype(np.uint8)  # payloads
        index, codec = self._kinds, self._codec
        ids = frame_id.tolist()
        kinds = list(map(index.get, zip(ids, itertools.repeat(False), senders, strict=False)))
        if None in kinds:  # kinds are numbered as first seen, as can_frame does
            kinds = [codec.kind(f, False, s) if k is None else k
                     for f, s, k in zip(ids, senders, kinds, strict=True)]
        kind = np.array(kinds, dtype=np.int64)
        if self._raw[0]:  # the frames can_frame kept go first
            with sigint_deferred():
                self._queue_raw()
        start = 0
        while start < n:  # drained where PENDING_FRAMES can_frame calls would drain
            stop = min(n, start + self._room)
            # one append: a Ctrl-C leaves the batch queued or not (the counts only say
            # when to drain)
            self._queue.append((t_ns[start:stop], kind[start:stop], data[start:stop],
                                dlc[start:stop]))
            self._queued += stop - start
            self._room = PENDING_FRAMES - self._queued
            if self._room <= 0:
                with sigint_deferred():
                    self._drain()
            start = stop
        self.last_t_ns = int(t_ns[-1])

    def _few(self, t_ns: np.ndarray, frame_id: np.ndarray, data: np.ndarray,
             dlc: np.ndarray, senders: Sequence[str]) -> None:
        """can_batch of a few frames: numpy's cost per call would outweigh them, so they
        join can_frame's lists, as can_frame would put them there."""
        ids, lengths = frame_id.tolist(), dlc.tolist()
        if not ids:
            return
        rows = data.tobytes() if data.dtype == np.uint8 else data.astype(np.uint8).tobytes()
        times, kinds, payloads = self._raw
        if len(payloads) + len(ids) >= self._room:  # a drain on the way: frame by frame
            _check_ranges((min(ids), max(ids)), (min(lengths), max(lengths)))
            self._few_one_by_one(t_ns.tolist(), ids, rows, lengths, senders)
            return
        times_in = t_ns.tolist()
        before = len(times), len(kinds), len(payloads)
        times += times_in  # times, kinds, payloads in this order (see can_frame)
        index = self._kinds
        at = 0
        for f, length, sender in zip(ids, lengths, senders, strict=False):
            if not (0 <= f <= 0x7FF and 0 <= length <= 8):
                self._refuse_few(before, ids, lengths)
            kind = index.get((f, False, sender))
            if kind is None:  # kinds are numbered as first seen, as can_frame does
                if not (0 <= min(ids) and max(ids) <= 0x7FF and 0 <= min(lengths)
                        and max(lengths) <= 8):  # no kind numbered for a batch refused
                    self._refuse_few(before, ids, lengths)
                kind = self._codec.kind(f, False, sender)
            kinds.append(kind)
            payloads.append(rows[at:at + length])
            at += 8
        self.last_t_ns = times_in[-1]

    def _refuse_few(self, before: tuple[int, int, int], ids: list[int],
                    lengths: list[int]) -> None:
        """Take back what _few appended of a batch out of range, and say why (ValueError)."""
        times, kinds, payloads = self._raw
        del times[before[0]:], kinds[before[1]:], payloads[before[2]:]
        _check_ranges((min(ids), max(ids)), (min(lengths), max(lengths)))

    def _few_one_by_one(self, times_in: list[int], ids: list[int], rows: bytes,
                        lengths: list[int], senders: Sequence[str]) -> None:
        """_few's frames one at a time, drained where can_frame would drain."""
        index, codec = self._kinds, self._codec
        times, kinds, payloads = self._raw
        for k, (t, f, length, sender) in enumerate(zip(times_in, ids, lengths, senders,
                                                       strict=True)):
            kind = index.get((f, False, sender))
            if kind is None:
                kind = codec.kind(f, False, sender)
            times.append(t)
            kinds.append(kind)
            payloads.append(rows[8 * k:8 * k + length])
            self.last_t_ns = t
            if len(payloads) >= self._room:
                with sigint_deferred():
                    self._drain()
                times, kinds, payloads = self._raw

    def bat_state(self, t_ns: int, angle_rad: float, omega_rad_s: float,
                  torque_nm: float) -> None:
        """The bat's joint as `foxglove.JointStates` (position rad, velocity rad/s, effort N.m)."""
        cid = self._channels.get(lt.BAT_JOINT)
        if cid is None or type(t_ns) is not int:
            joint: dict[str, Any] = {"name": lt.BAT_JOINT_NAME}
            for key, value in (("position", angle_rad), ("velocity", omega_rad_s),
                               ("effort", torque_nm)):
                if math.isfinite(value):
                    joint[key] = float(value)
            self._json(lt.BAT_JOINT, lt.JOINT_STATES_JSONSCHEMA, t_ns, {"joints": [joint]},
                       lt.JOINT_UNITS)
            return
        # 250 a second: what _json gives (json.dumps writes floats as repr; bytes' %a is
        # ascii(repr), the same for a float), without its generic walk through the message
        data = _JOINT % divmod(self.start_ns + t_ns, NS_PER_S)
        for field, value in ((b',"position":%a', angle_rad), (b',"velocity":%a', omega_rad_s),
                             (b',"effort":%a', torque_nm)):
            if math.isfinite(value):
                data += field % float(value)
        self._add(cid, self.start_ns + t_ns, data + b"}]}", 0)
        self.last_t_ns = max(self.last_t_ns, t_ns)

    def robot_description(self, urdf: bytes, t_ns: int = 0) -> None:
        """The rig as a URDF (`foxglove.RobotDescription`, embedded); SessionLog writes
        batrig's at the start."""
        cid = self._channels.get(lt.ROBOT_DESCRIPTION) or self._channel(
            lt.ROBOT_DESCRIPTION, lt.ROBOT_DESCRIPTION_JSONSCHEMA)
        body = {"url": "", "format": "urdf", "data": base64.b64encode(urdf).decode()}
        self._add(cid, self.start_ns + t_ns, json.dumps(body, separators=(",", ":")).encode(), 0)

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
        self._json(lt.HOST_REPORT, lt.report_jsonschema(), t_ns, report)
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

    def _queue_raw(self) -> None:
        """Move the frames can_frame kept into the queue, as arrays."""
        (t_ns, kinds, payloads), self._raw = self._raw, ([], [], [])
        n = len(payloads)  # the lists' common length (see can_frame)
        if not n:
            return
        dlc = _small_ints(lambda: map(len, payloads), n)
        data = padded(b"".join(payloads), dlc, max(8, int(dlc.max())))
        kind = _small_ints(lambda: itertools.islice(kinds, n), n)
        self._queue.append((np.fromiter(t_ns, dtype=np.int64, count=n), kind, data, dlc))
        self._queued += n
        self._room = PENDING_FRAMES - self._queued

    def _drain(self) -> None:
        """Write the frames kept since the last drain: raw, then their decoded signals."""
        self._queue_raw()
        queue, self._queue, self._queued = self._queue, [], 0
        self._room = PENDING_FRAMES
        if not queue:
            return
        if self._add is not self._sink.add:
            _refuse()
        if len(queue) == 1:  # every queued payload is zero-padded past its dlc
            t_ns, kind, data, dlc = queue[0]
        else:
            t_ns = np.concatenate([q[0] for q in queue])
            kind = np.concatenate([q[1] for q in queue])
            dlc = np.concatenate([q[3] for q in queue])
            width = max(q[2].shape[1] for q in queue)
            data = np.zeros((len(t_ns), width), dtype=np.uint8)
            at = 0
            for q in queue:
                data[at:at + len(q[0]), :q[2].shape[1]] = q[2]
                at += len(q[0])
        for block in self._codec.records(
                self._frames_cid, self._seq, t_ns + self.start_ns, kind, data, dlc,
                lambda k: self._register(k.topic, k.schema_name, k.schema, k.units)):
            self._sink.add_records(*block)
        self._seq = (self._seq + len(t_ns)) & 0xFFFFFFFF

    def _register(self, topic: str, name: str, data: bytes,
                  units: Mapping[str, str] | None = None,
                  encoding: tuple[str, str] = (lt.PROTOBUF_ENCODING, lt.PROTOBUF_ENCODING)
                  ) -> int:
        """The channel of a topic, its schema and channel registered on first use.

        :param encoding: (schema encoding, message encoding).
        """
        cid = self._channels.get(topic)
        if cid is None:
            sid = self._schemas.get(name)
            if sid is None:
                sid = self._schemas[name] = self._writer.register_schema(
                    name=name, encoding=encoding[0], data=data)
            meta = {lt.UNITS_KEY: json.dumps(dict(units), sort_keys=True)} if units else {}
            cid = self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding=encoding[1], schema_id=sid, metadata=meta)
        return cid

    def _channel(self, topic: str, schema: dict[str, Any],
                 units: Mapping[str, str] | None = None) -> int:
        cid = self._channels.get(topic)
        if cid is None:
            units = lt.schema_units(schema) if units is None else units
            cid = self._register(topic, schema["title"], lt.schema_bytes(schema), units,
                                 (lt.JSON_SCHEMA_ENCODING, lt.JSON_ENCODING))
        return cid

    def _json(self, topic: str, schema: dict[str, Any], t_ns: int, body: Mapping[str, Any],
              units: Mapping[str, str] | None = None) -> None:
        cid = self._channels.get(topic) or self._channel(topic, schema, units)
        message = {"timestamp": stamp(self.start_ns + t_ns)}
        message.update((k, v) for k, v in finite(dict(body)).items() if k != "timestamp")
        data = json.dumps(message, separators=(",", ":"), allow_nan=False).encode()
        self._add(cid, self.start_ns + t_ns, data, 0)
        self.last_t_ns = max(self.last_t_ns, t_ns)

    def _mark_interrupted(self, exc: BaseException) -> None:
        reason = type(exc).__name__ + (f": {exc}" if str(exc) else "")
        self.plc_event(self.last_t_ns, f"session interrupted ({reason}) after "
                       f"{self.shots} shots", level=lt.WARNING, name="session")
        self._writer.add_metadata(lt.INTERRUPTED_METADATA, sealed.seal(
            lt.INTERRUPTED_METADATA,
            {"reason": reason, "t_ns": str(self.last_t_ns), "shots": str(self.shots)}))


def finite(value: Any) -> Any:
    """JSON-ready copy: numpy to Python, NaN/inf and None fields left out (a field is
    absent or of its one type); inside lists None stands for them."""
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            v = finite(v)
            if v is not _ABSENT and v is not None:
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


def _batch_arrays(t_ns: np.ndarray, frame_id: np.ndarray, data: np.ndarray, dlc: np.ndarray,
                  senders: Sequence[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                   np.ndarray]:
    """can_batch's arguments as arrays of the shapes it takes (else one ValueError); can_batch
    takes arrays of those shapes as they are."""
    t_ns, frame_id = np.asarray(t_ns), np.asarray(frame_id)
    data, dlc = np.asarray(data), np.asarray(dlc)
    n = len(t_ns)
    shapes = {"t_ns": (t_ns.shape, (n,)), "frame_id": (frame_id.shape, (n,)),
              "data": (data.shape, (n, 8)), "dlc": (dlc.shape, (n,)),
              "senders": ((len(senders),), (n,))}
    for name, (got, want) in shapes.items():
        if got != want:
            raise ValueError(f"can_batch: {name} has shape {got}, not {want}")
    return t_ns, frame_id, data, dlc


def _check_values(frame_id: np.ndarray, dlc: np.ndarray) -> None:
    """can_batch's ids and lengths (non-empty arrays) in range, else one ValueError."""
    _check_ranges((int(frame_id.min()), int(frame_id.max())), (int(dlc.min()), int(dlc.max())))


def _check_ranges(ids: tuple[int, int], lengths: tuple[int, int]) -> None:
    """(lowest, highest) frame id and dlc of a batch in range, else one ValueError."""
    if ids[0] < 0 or ids[1] > 0x7FF:
        raise ValueError("can_batch: frame ids must be standard (0..0x7FF)")
    if lengths[0] < 0 or lengths[1] > 8:
        raise ValueError("can_batch: dlc must be 0..8")


def _small_ints(values: Callable[[], Iterable[int]], n: int) -> np.ndarray:
    """The n non-negative ints `values()` gives as int64, through bytes while they fit in
    one (a third faster than numpy reading Python ints one by one)."""
    try:
        return np.frombuffer(bytes(values()), dtype=np.uint8).astype(np.int64)
    except ValueError:  # one is 256 or more
        return np.fromiter(values(), dtype=np.int64, count=n)


def _refuse(*_args: Any) -> None:
    raise ValueError("the log is closed")
