"""The log's hot path into `mcap.writer.Writer` (used by `writer.SessionLog` only).

`Writer.add_message` costs about 2.5 us a message in mcap 1.6 (a dataclass, nine small
writes, a seek back to patch the length); the session logs two messages per CAN frame at
~4000 frames per simulated second and must run ten times faster than real time. `MessageSink`
appends the same record to the writer's open chunk in one write and updates the same
index and statistics, so the file is byte-identical to one written with `add_message`
(a test checks this) at about a quarter of the cost. It needs the writer's internals as
mcap 1.x has them (pyproject pins mcap >=1.1,<2); if they are not there it falls back to
the public `add_message` with a RuntimeWarning, never silently (a test checks both).

A KeyboardInterrupt can land between two statements of the hot path. `repair()` rebuilds
the open chunk's index and the statistics from the chunk bytes themselves (cutting off a
record left half-written), so a file finished after an interrupt is consistent. Writing a
chunk out (and the footer) runs under `sigint_deferred()`: a Ctrl-C waits until it is done.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import signal
import struct
import threading
import warnings
from collections.abc import Iterator
from typing import Any

from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import Writer

_MESSAGE = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish time
_RECORD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQ")
_MIN_LENGTH = {Opcode.MESSAGE: 22, Opcode.CHANNEL: 18, Opcode.SCHEMA: 14}


class _Index(MessageIndex):
    """A chunk's message index for one channel, written in one pack (same bytes)."""

    def write(self, stream: Any) -> None:
        n = len(self.records)
        stream.write(struct.pack(f"<BQHI{2 * n}Q", Opcode.MESSAGE_INDEX, 6 + 16 * n,
                                 self.channel_id, 16 * n,
                                 *itertools.chain.from_iterable(self.records)))


class MessageSink:
    """`add(channel_id, t_ns, data, sequence)`: Writer.add_message with log = publish time."""

    def __init__(self, writer: Writer, fast: bool = True) -> None:
        self._writer = writer
        self._cb: Any = getattr(writer, "_Writer__chunk_builder", None)
        self._stats: Any = getattr(writer, "_Writer__statistics", None)
        self._chunks: Any = getattr(writer, "_Writer__chunk_indices", None)
        self._size: Any = getattr(writer, "_Writer__chunk_size", None)
        self._finalize: Any = getattr(writer, "_Writer__maybe_finalize_chunk", None)
        buffer = getattr(getattr(self._cb, "record_writer", None), "_buffer", None)
        usable = isinstance(buffer, io.BytesIO) and None not in (
            self._stats, self._chunks, self._size, self._finalize)
        if fast and not usable:
            warnings.warn("mcap's Writer no longer has the internals the log's hot path uses: "
                          "logging through Writer.add_message, about 4x slower", RuntimeWarning,
                          stacklevel=2)
        self.fast = fast and usable
        self._snapshot: tuple[int, int, dict[int, int], int, int] | None = None
        self.add = self._add_fast if self.fast else self._add_public

    def _add_public(self, channel_id: int, t_ns: int, data: bytes, sequence: int = 0) -> None:
        self._writer.add_message(channel_id=channel_id, log_time=t_ns, data=data,
                                 publish_time=t_ns, sequence=sequence)

    def _add_fast(self, channel_id: int, t_ns: int, data: bytes, sequence: int = 0) -> None:
        cb = self._cb
        stats = self._stats
        if cb.num_messages == 0:  # first message of a chunk: what repair() starts from
            self._snapshot = (len(self._chunks), stats.message_count,
                              dict(stats.channel_message_counts), stats.message_start_time,
                              stats.message_end_time)
        buf = cb.record_writer._buffer
        pos = buf.tell()
        size = len(data)
        buf.write(_MESSAGE.pack(5, 22 + size, channel_id, sequence, t_ns, t_ns) + data)
        index = cb.message_indices.get(channel_id)
        if index is None:
            index = cb.message_indices[channel_id] = _Index(channel_id, [])
        index.records.append((t_ns, pos))
        if cb.num_messages == 0 or t_ns < cb.message_start_time:
            cb.message_start_time = t_ns
        if t_ns > cb.message_end_time:
            cb.message_end_time = t_ns
        cb.num_messages += 1
        if stats.message_count == 0 or t_ns < stats.message_start_time:
            stats.message_start_time = t_ns
        if t_ns > stats.message_end_time:
            stats.message_end_time = t_ns
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1
        if pos + 31 + size > self._size:
            with sigint_deferred():  # a chunk is written whole or not at all
                self._finalize()

    def add_many(self, channel_id: int, messages: list[tuple[int, bytes]],
                 sequence: int | None = None) -> None:
        """add(channel_id, t_ns, data, seq) for each (t_ns, data) in order, seq 0 or counting
        up from `sequence` (mod 2**32): the same bytes, and
        the same state once a chunk is written (the log's decoded frames come in thousands
        to one channel). Each chunk's share is written in one piece, its index and the
        statistics brought up after; repair() rebuilds both from the bytes, as for add()."""
        if not self.fast:
            for k, (t_ns, data) in enumerate(messages):
                self._add_public(channel_id, t_ns, data,
                                 0 if sequence is None else (sequence + k) & 0xFFFFFFFF)
            return
        cb, stats, size, pack = self._cb, self._stats, self._size, _MESSAGE.pack
        i, total = 0, len(messages)
        while i < total:
            if cb.num_messages == 0:  # as in _add_fast
                self._snapshot = (len(self._chunks), stats.message_count,
                                  dict(stats.channel_message_counts), stats.message_start_time,
                                  stats.message_end_time)
            buf = cb.record_writer._buffer
            pos = buf.tell()
            parts, rows, full = [], [], False
            j = i
            while j < total:  # up to the message that ends past the chunk size (add() then
                t_ns, data = messages[j]  # writes the chunk out)
                n = len(data)
                seq = 0 if sequence is None else (sequence + j) & 0xFFFFFFFF
                parts += (pack(5, 22 + n, channel_id, seq, t_ns, t_ns), data)
                rows.append((t_ns, pos))
                pos += 31 + n
                j += 1
                if pos > size:
                    full = True
                    break
            buf.write(b"".join(parts))
            index = cb.message_indices.get(channel_id)
            if index is None:
                index = cb.message_indices[channel_id] = _Index(channel_id, [])
            index.records.extend(rows)
            times = [t for t, _ in rows]
            first, last, count = min(times), max(times), j - i
            if cb.num_messages == 0 or first < cb.message_start_time:
                cb.message_start_time = first
            if last > cb.message_end_time:
                cb.message_end_time = last
            cb.num_messages += count
            if stats.message_count == 0 or first < stats.message_start_time:
                stats.message_start_time = first
            if last > stats.message_end_time:
                stats.message_end_time = last
            stats.channel_message_counts[channel_id] += count
            stats.message_count += count
            if full:
                with sigint_deferred():  # a chunk is written whole or not at all
                    self._finalize()
            i = j

    def repair(self) -> None:
        """Make the open chunk, its index and the statistics agree again (after an interrupt)."""
        if not self.fast:
            return
        cb = self._cb
        buf = cb.record_writer._buffer
        data = buf.getvalue()
        pos, messages = 0, []
        while pos + 9 <= len(data):
            opcode, length = _RECORD.unpack_from(data, pos)
            if pos + 9 + length > len(data) or length < _MIN_LENGTH.get(opcode, 0):
                break  # a record cut short (or a length never patched)
            if opcode == Opcode.MESSAGE:
                channel_id, _, t_ns = _MESSAGE_HEAD.unpack_from(data, pos + 9)
                messages.append((channel_id, t_ns, pos))
            pos += 9 + length
        buf.seek(pos)
        buf.truncate()
        cb.message_indices.clear()
        for channel_id, t_ns, at in messages:
            index = cb.message_indices.get(channel_id)
            if index is None:
                index = cb.message_indices[channel_id] = _Index(channel_id, [])
            index.records.append((t_ns, at))
        times = [t for _, t, _ in messages]
        cb.num_messages = len(messages)
        cb.message_start_time = min(times, default=0)
        cb.message_end_time = max(times, default=0)
        snap = self._snapshot
        if snap is None or snap[0] != len(self._chunks):
            return  # no message was begun in this chunk: the statistics are whole
        _, count, counts, start, end = snap
        stats = self._stats
        stats.channel_message_counts.clear()
        stats.channel_message_counts.update(counts)
        for channel_id, _, _ in messages:
            stats.channel_message_counts[channel_id] += 1
        stats.message_count = count + len(messages)
        stats.message_start_time = min([start] * (count > 0) + times, default=0)
        stats.message_end_time = max([end] + times)


@contextlib.contextmanager
def sigint_deferred() -> Iterator[None]:
    """Hold a Ctrl-C until the block is done (it must not stop a chunk or footer half-way)."""
    if threading.current_thread() is not threading.main_thread() or (
            signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, _frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt
