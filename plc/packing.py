"""Frames of the DBC packed and unpacked without cantools' generic machinery.

cantools' `Message.encode` and `decode` go through bitstruct formats, dict checks and
choice handling: 3-5 us a frame, while the machine, the PLC and the host between them
handle ~3600 frames per simulated second. A batrig frame's layout is fixed: little-endian
integer signals in at most 8 bytes, so a frame is one integer with each raw value shifted
into place. `FrameLayout` is built once per DBC message and gives what cantools gives:

- `encode(values)` = `Message.encode(values, scaling=True, strict=False)`: the same
  physical-to-raw rounding (cantools' own arithmetic), OverflowError for a raw value that
  does not fit its bits (as bitstruct raises);
- `decode(data)` = `Message.decode(data, decode_choices=False)`: the same ints and floats,
  a longer payload cut to the frame's length, a shorter one refused by cantools itself.

A message whose layout is not like that (big-endian, IEEE float, multiplexed, longer than
8 bytes) is handed to cantools whole. tests/test_plc_packing.py checks both directions against
cantools for every frame of the DBC.

An E2E-protected frame (plc/e2e.py) is sealed here, so that every sender's frame carries
its CRC: encode() and packer() take every signal but `Crc` (a `Crc` given is ignored) and
compute it from the others, after the data id. Decoding returns the Crc as sent; checking
it is the receiver's (e2e.Receiver).
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from typing import Any, NamedTuple

from cantools.database.can import Message
from cantools.database.conversion import BaseConversion, IdentityConversion, LinearConversion

from .e2e import Profile
from .fieldbus import message

# How a signal's physical value becomes its raw value (and back), by conversion class.
IDENTITY, LINEAR, OTHER = 0, 1, 2


class SignalPlan(NamedTuple):
    """How encode() makes one signal's bits of the frame word (the numbers it is written
    from): raw = round(value) (IDENTITY) or round((value - offset) / scale) (LINEAR), an
    OverflowError unless raw_lo <= raw <= raw_hi, then (raw & mask) << start."""

    kind: int
    scale: float
    offset: float
    start: int
    length: int
    mask: int
    raw_lo: int
    raw_hi: int
    signed: bool


def _numeric(signal: Any) -> BaseConversion:
    """The signal's conversion for numbers (its choices, if any, left out), as cantools
    builds it: a signal with a value table converts numbers exactly as one without."""
    conv = signal.conversion
    return BaseConversion.factory(scale=conv.scale, offset=conv.offset, choices=None,
                                  is_float=conv.is_float)


def _kind(conv: BaseConversion) -> int:
    if type(conv) is IdentityConversion and not conv.is_float:
        return IDENTITY  # raw = round(value); decoded: the raw int
    if type(conv) is LinearConversion and not conv.is_float:
        return LINEAR  # raw = round((value - offset) / scale); decoded: raw * scale + offset
    return OTHER  # anything else: cantools' conversion object does it


def signal_plan(signal: Any) -> SignalPlan:
    """The plan of one integer signal (see SignalPlan)."""
    conv = _numeric(signal)
    mask = (1 << signal.length) - 1
    half = 1 << (signal.length - 1)
    lo, hi = (-half, half - 1) if signal.is_signed else (0, mask)
    return SignalPlan(_kind(conv), conv.scale, conv.offset, signal.start, signal.length, mask,
                      lo, hi, signal.is_signed)


def packable(definition: Message) -> bool:
    """True when every signal is a little-endian integer inside an 8-byte frame."""
    return (definition.length <= 8 and not definition.is_multiplexed()
            and not definition.is_container
            and all(s.byte_order == "little_endian" and not s.conversion.is_float
                    and s.start + s.length <= 8 * definition.length
                    for s in definition.signals))


CRC_SIGNAL = "Crc"


def e2e_profile(definition: Message) -> Profile | None:
    """The E2E profile of a DBC message (its E2EDataId attribute set), else None."""
    attrs = definition.dbc.attributes if definition.dbc is not None else {}
    attr = attrs.get("E2EDataId")
    return Profile(definition) if attr is not None and int(attr.value) else None


class FrameLayout:
    """Encoder and decoder of one DBC message (see the module docstring).

    The two are Python functions written for the message's layout when it is built (the
    source is in `source`): one expression a signal, the scales and offsets cantools' own
    numbers, where a loop over a table of signals spent most of its time looking them up.
    """

    __slots__ = ("definition", "name", "frame_id", "length", "fast", "source", "plans", "e2e",
                 "_encode", "_decode", "_names", "_all", "_ranges", "_scope", "_packers",
                 "_unpackers")

    def __init__(self, definition: Message) -> None:
        self.definition = definition
        self.name = definition.name
        self.frame_id = definition.frame_id
        self.length = definition.length
        self.fast = packable(definition)
        self.e2e = e2e_profile(definition)
        self.source = _source(definition) if self.fast else ""
        # each signal's plan by name, what the source is written from (a packable layout's)
        self.plans = {s.name: signal_plan(s) for s in definition.signals} if self.fast else {}
        scope: dict[str, Any] = {"OverflowError": OverflowError}
        for i, s in enumerate(definition.signals):
            conv = _numeric(s)
            scope[f"s{i}"], scope[f"o{i}"], scope[f"c{i}"] = conv.scale, conv.offset, conv
        exec(self.source, scope)  # noqa: S102 - the source above, from the DBC's numbers
        self._encode, self._decode = scope.get("encode"), scope.get("decode")
        self._scope = scope
        self._packers: dict[tuple[str, ...], Any] = {}
        self._unpackers: dict[tuple[str, ...], Any] = {}
        self._all = frozenset(s.name for s in definition.signals)
        self._names = self._all - {CRC_SIGNAL} if self.e2e else self._all  # what a sender gives
        # what strict=True accepts without a closer look: cantools' own bounds
        inf = float("inf")
        self._ranges = tuple(
            (s.name, -inf if s.minimum is None else s.minimum - abs(s.conversion.scale) * 1e-6,
             inf if s.maximum is None else s.maximum + abs(s.conversion.scale) * 1e-6)
            for s in definition.signals if s.name in self._names)

    def encode(self, values: Mapping[str, Any]) -> bytes:
        """The payload of a frame with these physical values (every signal needed)."""
        if self.fast:
            try:
                w = self._encode(values)
            except TypeError:  # a choice name, not a number: cantools looks it up
                pass
            else:
                if self.e2e is not None:
                    w = self.e2e.seal_word(w)
                return w.to_bytes(self.length, "little")
        return self._cantools(values, strict=False)

    def _cantools(self, values: Mapping[str, Any], strict: bool) -> bytes:
        """cantools' own encode (sealed when the frame is protected)."""
        if self.e2e is None:
            return self.definition.encode(dict(values), scaling=True, strict=strict)
        data = self.definition.encode({**values, CRC_SIGNAL: 0}, scaling=True, strict=strict)
        return self.e2e.seal(data)

    def packer(self, order: tuple[str, ...]) -> Any:
        """pack(*values) -> payload: encode() of numbers given in `order` (every signal once),
        for a device that sends the same frame thousands of times a second."""
        fn = self._packers.get(order)
        if fn is None:
            if not self.fast or sorted(order) != sorted(self._names):
                raise ValueError(f"{self.name}: a packer takes every signal once, not {order}")
            where = {name: f"a{j}" for j, name in enumerate(order)}
            body = _encode_lines(self.definition, lambda name: where[name])
            args = ", ".join(where[name] for name in order)
            seal = ["    w = e2e.seal_word(w)"] if self.e2e is not None else []
            self._scope["e2e"] = self.e2e
            source = "\n".join([f"def pack({args}):", *body[1:-1], *seal,
                                 f"    return w.to_bytes({self.length}, 'little')", ""])
            exec(source, self._scope)  # noqa: S102 - as in __init__
            fn = self._packers[order] = self._scope.pop("pack")
        return fn

    def unpacker(self, order: tuple[str, ...]) -> Any:
        """unpack(word) -> tuple: the values decode() gives of the signals in `order`, from
        the payload as a little-endian integer (a packable layout's; its first `length`
        bytes), for a reader that wants a few signals of a frame thousands of times a second."""
        fn = self._unpackers.get(order)
        if fn is None:
            if not self.fast or not set(order) <= self._all:
                raise ValueError(f"{self.name}: no unpacker of {order}")
            index = {s.name: i for i, s in enumerate(self.definition.signals)}
            lines = []
            for name in order:
                i = index[name]
                lines += _decode_lines(i, signal_plan(self.definition.signals[i]))
            names = ", ".join(f"v{index[name]}" for name in order)
            source = "\n".join(["def unpack(w):", *lines, f"    return ({names},)", ""])
            exec(source, self._scope)  # noqa: S102 - as in __init__
            fn = self._unpackers[order] = self._scope.pop("unpack")
        return fn

    def encode_strict(self, values: Mapping[str, Any]) -> bytes:
        """encode() = `Message.encode(values, strict=True)`: exactly the message's signals,
        each within its range. Anything else (a choice name, a value outside) goes through
        cantools, which raises as it always did (or accepts a choice's number)."""
        try:
            keys = values.keys()
            checked = self.fast and (keys == self._names or keys == self._all) and all(
                lo <= values[name] <= hi for name, lo, hi in self._ranges)
        except TypeError:  # not a number
            checked = False
        if checked:
            return self.encode(values)
        return self._cantools(values, strict=True)

    def decode(self, data: bytes | bytearray) -> dict[str, Any]:
        """Physical values of a payload, in DBC signal order."""
        n = len(data)
        if not self.fast or n < self.length:
            return self.definition.decode(bytes(data), decode_choices=False)
        if n > self.length:
            data = data[:self.length]
        return self._decode(int.from_bytes(data, "little"))


def _source(definition: Message) -> str:
    """encode(values) -> int and decode(word) -> dict for a packable message.

    Signal i's scale, offset and numeric conversion are the names s{i}, o{i}, c{i}.
    """
    enc = _encode_lines(definition, lambda name: f"values[{name!r}]")
    dec = [line for i, s in enumerate(definition.signals)
           for line in _decode_lines(i, signal_plan(s))]
    fields = ", ".join(f"{s.name!r}: v{i}" for i, s in enumerate(definition.signals))
    return "\n".join([*enc, "", "def decode(w):", *dec, f"    return {{{fields}}}", ""])


def _decode_lines(i: int, p: SignalPlan) -> list[str]:
    """The lines that set v{i}, signal i's decoded value, from the frame word w."""
    lines = []
    if p.signed:
        raw = f"r{i}"
        lines += [f"    {raw} = w >> {p.start} & {p.mask}",
                  f"    if {raw} & {-p.raw_lo}:", f"        {raw} -= {p.mask + 1}"]
    else:
        raw = f"(w >> {p.start} & {p.mask})"
    lines.append(f"    v{i} = " + (raw if p.kind == IDENTITY else
                                   f"{raw} * s{i} + o{i}" if p.kind == LINEAR else
                                   f"c{i}.raw_to_scaled({raw}, False)"))
    return lines


@cache
def layout(name: str) -> FrameLayout:
    """The (shared) layout of one DBC message by name."""
    return FrameLayout(message(name))


def _encode_lines(definition: Message, value: Any) -> list[str]:
    """The lines of encode(values) -> int: value(name) is the expression of a signal's value."""
    lines = ["def encode(values):", "    w = 0"]
    sealed = e2e_profile(definition) is not None  # the Crc is computed after, not given
    for i, s in enumerate(definition.signals):
        if sealed and s.name == CRC_SIGNAL:
            continue
        p, v = signal_plan(s), value(s.name)
        lines.append("    raw = " + (f"round({v})" if p.kind == IDENTITY else
                                     f"round(({v} - o{i}) / s{i})" if p.kind == LINEAR else
                                     f"c{i}.numeric_scaled_to_raw({v})"))
        kind = "Signed" if p.signed else "Unsigned"
        lines += [f"    if not {p.raw_lo} <= raw <= {p.raw_hi}:",
                  f"        raise OverflowError(f'{kind} integer value {{raw}} out of range.')",
                  f"    w |= (raw & {p.mask}) << {p.start}"]
    return [*lines, "    return w"]
