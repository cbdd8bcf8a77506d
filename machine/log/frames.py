"""CAN frames as log messages: the raw frame and its decoded signals, as JSON bytes.

This is the log's hot path (about 4000 frames per simulated second), so each
(identifier, extended, sender) gets an encoder with its JSON text prepared once. The raw
frame is formatted at once (time, length, base64 payload). Decoding waits: the frame's
time and payload are kept, and `drain()` decodes all frames of one type at once with
numpy (little-endian integer signals, as the batrig DBC has them; any other layout goes
through cantools frame by frame), giving the same values as `Message.decode(data,
decode_choices=False)`. The JSON is what `json.dumps` would give, minus the spaces.
"""

from __future__ import annotations

import base64
import json
import math
from dataclasses import dataclass
from decimal import Decimal
from typing import Any

import numpy as np
from cantools.database.can import Database, Message
from cantools.database.errors import DecodeError

from ..units import NS_PER_S
from . import topics as lt

_TIME = b'{"timestamp":{"sec":%d,"nsec":%d}'


def _literal(text: str) -> bytes:
    """A JSON string literal, safe inside a %-format."""
    return json.dumps(text).encode().replace(b"%", b"%%")


def stamp(t_ns: int) -> dict[str, int]:
    """Session time as a Foxglove time object."""
    sec, nsec = divmod(t_ns, NS_PER_S)
    return {"sec": sec, "nsec": nsec}


@dataclass(frozen=True)
class FrameType:
    """What the log registers for one kind of frame: its decoded topic, if decodable."""

    name: str  # DBC frame name, '' when the identifier is not in the DBC
    topic: str | None  # /can/<name>, None when the frame is not decoded
    schema: dict[str, Any] | None
    units: dict[str, str]


def _integral(s: Any) -> bool:
    """True when cantools decodes the signal to ints (integer scale and offset)."""
    return not s.is_float and isinstance(s.scale, int) and isinstance(s.offset, int)


def decimals(s: Any) -> int:
    """Decimal places of a signal's resolution (scale and offset): 0.025 -> 3.

    A decoded value raw * scale + offset is rounded to them, so 48 * 0.025 - 20 is logged
    as -18.8 (what the device meant), not -18.799999999999997.
    """
    places = [-int(Decimal(repr(float(x))).as_tuple().exponent) for x in (s.scale, s.offset)]
    return max(0, *places)


def _vectorisable(definition: Message) -> bool:
    return definition.length <= 8 and not definition.is_multiplexed() and all(
        s.byte_order == "little_endian" and not s.is_float and s.length < 64
        and s.start + s.length <= 64
        for s in definition.signals)


def decode_rows(definition: Message, payloads: list[bytes]) -> list[tuple[Any, ...] | None]:
    """Decoded signal values of many frames of one type, in DBC signal order.

    Values are cantools' `Message.decode(data, decode_choices=False)` rounded to the
    signal's resolution (`decimals`). A payload shorter than the frame gives None.
    """
    if not _vectorisable(definition):
        places = [None if _integral(s) else decimals(s) for s in definition.signals]
        rows: list[tuple[Any, ...] | None] = []
        for data in payloads:
            try:
                values = definition.decode(data, decode_choices=False).values()
            except DecodeError:
                rows.append(None)
                continue
            rows.append(tuple(v if d is None or not isinstance(v, float) or not math.isfinite(v)
                              else round(v, d) for v, d in zip(values, places, strict=True)))
        return rows
    length = definition.length
    joined = b"".join(payloads)
    if length and len(joined) == length * len(payloads) and all(
            len(d) == length for d in payloads):
        # every payload exactly the frame's length (the usual case): the words in one go
        ok = None
        word_bytes = np.zeros((len(payloads), 8), dtype=np.uint8)
        word_bytes[:, :length] = np.frombuffer(joined, dtype=np.uint8).reshape(-1, length)
        word = word_bytes.view("<u8").ravel()
    else:
        ok = [len(d) >= length for d in payloads]
        packed = b"".join(d[:8].ljust(8, b"\0") for d, good in zip(payloads, ok, strict=True)
                          if good)
        word = np.frombuffer(packed, dtype="<u8")
    columns = []
    for s in definition.signals:
        raw = (word >> np.uint64(s.start)) & np.uint64((1 << s.length) - 1)
        value = raw.astype(np.int64)
        if s.is_signed:
            half = 1 << (s.length - 1)
            value = (value ^ half) - half
        if _integral(s):
            value = value * s.scale + s.offset  # cantools keeps these integers
        else:
            value = np.round(value.astype(np.float64) * s.scale + s.offset, decimals(s))
        columns.append(value.tolist())
    if ok is None:
        return list(zip(*columns, strict=True))
    decoded = iter(zip(*columns, strict=True))
    return [next(decoded) if good else None for good in ok]


class FrameEncoder:
    """JSON of one kind of frame: `raw(t_ns, data)` now, the signals at `drain()`."""

    __slots__ = ("frame_type", "pending", "errors", "_raw", "_sig", "_definition", "_finite")

    def __init__(self, arbitration_id: int, extended: bool, sender: str,
                 definition: Message | None) -> None:
        name = definition.name if definition is not None else ""
        self._raw = (_TIME + b',"id":%d,"extended":%s,"dlc":%%d,"data":"%%s","sender":%s,'
                     b'"name":%s}' % (arbitration_id, b"true" if extended else b"false",
                                      _literal(sender), _literal(name)))
        self._definition = definition
        self.pending: list[tuple[int, bytes]] = []  # (t_ns, payload) not yet decoded
        self.errors = 0  # frames whose payload did not decode (logged raw only)
        if definition is None:
            self._sig = b""
            self._finite = True
            self.frame_type = FrameType(name, None, None, {})
            return
        fields = b"".join(b',"%s":%%%s' % (s.name.encode(), b"d" if _integral(s) else b"a")
                          for s in definition.signals)
        self._sig = _TIME + fields + b"}"
        # Integer-coded signals can never be NaN or infinite; IEEE float signals can.
        self._finite = not any(s.is_float for s in definition.signals)
        self.frame_type = FrameType(name, lt.CAN_PREFIX + name, lt.signals_schema(definition),
                                    lt.signal_units(definition))

    @property
    def decodes(self) -> bool:
        """True when the frame is in the DBC (its signals get a topic)."""
        return self._definition is not None

    def raw(self, t_ns: int, data: bytes | bytearray) -> bytes:
        """The raw-frame message (JSON bytes)."""
        sec, nsec = divmod(t_ns, NS_PER_S)
        return self._raw % (sec, nsec, len(data), base64.b64encode(data))

    def drain(self) -> list[tuple[int, bytes]]:
        """(t_ns, decoded-signals JSON) of every pending frame that decodes; clears pending."""
        pending, self.pending = self.pending, []
        if self._definition is None or not pending:
            return []
        rows = decode_rows(self._definition, [d for _, d in pending])
        sig = self._sig
        if self._finite and None not in rows:
            return [(t, sig % (t // NS_PER_S, t % NS_PER_S, *row))  # type: ignore[misc]
                    for (t, _), row in zip(pending, rows, strict=True)]
        out = []
        for (t_ns, _), row in zip(pending, rows, strict=True):
            if row is None:
                self.errors += 1
            elif self._finite:
                out.append((t_ns, sig % (*divmod(t_ns, NS_PER_S), *row)))
            else:
                out.append((t_ns, _json_finite(t_ns, self._definition, row)))
        return out


def _json_finite(t_ns: int, definition: Message, row: tuple[Any, ...]) -> bytes:
    """Decoded signals with float fields: NaN and infinities left out (JSON has none)."""
    body: dict[str, Any] = {"timestamp": stamp(t_ns)}
    body.update((s.name, v) for s, v in zip(definition.signals, row, strict=True)
                if not (isinstance(v, float) and not math.isfinite(v)))
    return json.dumps(body, separators=(",", ":")).encode()


class FrameCodec:
    """Encoders for every (identifier, extended, sender) seen, built from the DBC on demand."""

    def __init__(self, db: Database) -> None:
        self._db = db
        self.encoders: dict[tuple[int, bool, str], FrameEncoder] = {}

    def encoder(self, arbitration_id: int, extended: bool, sender: str) -> FrameEncoder:
        """The encoder of one kind of frame (created on first use)."""
        key = (arbitration_id, extended, sender)
        enc = self.encoders.get(key)
        if enc is None:
            try:
                definition = self._db.get_message_by_frame_id(arbitration_id)
            except KeyError:
                definition = None
            if definition is not None and definition.is_extended_frame != extended:
                definition = None
            enc = self.encoders[key] = FrameEncoder(arbitration_id, extended, sender,
                                                    definition)
        return enc

    @property
    def decode_errors(self) -> int:
        """Frames logged raw only because their payload did not decode."""
        return sum(e.errors for e in self.encoders.values())
