"""plc.packing against cantools, for every frame of the DBC, in both directions (an E2E frame's
Crc against crccheck's CRC-8 SAE J1850)."""

from __future__ import annotations

import numpy as np
import pytest
from cantools.database.errors import DecodeError
from crccheck.crc import Crc8SaeJ1850

from plc.fieldbus import database
from plc.packing import FrameLayout, layout

MESSAGES = database().messages


def _reference(msg, values) -> bytes:
    """cantools' payload, the Crc of a protected frame set as the profile says (_sealed)."""
    return _sealed(msg, msg.encode(values, scaling=True, strict=False))


def _sealed(msg, data: bytes) -> bytes:
    """data with a protected frame's Crc byte as crccheck's CRC-8 SAE J1850 of the data id
    (low byte first) and the bytes before it."""
    attr = msg.dbc.attributes.get("E2EDataId")
    if attr is None or not attr.value:
        return data
    prefix = bytes((attr.value & 0xFF, attr.value >> 8))
    return data[:-1] + bytes((Crc8SaeJ1850.calc(prefix + data[:-1]),))


def _random_payloads(length: int, rng: np.random.Generator, n: int) -> list[bytes]:
    edges = [b"\x00" * length, b"\xff" * length, b"\x80" * length, b"\x7f" * length]
    return edges + [rng.integers(0, 256, length, dtype=np.uint8).tobytes() for _ in range(n)]


@pytest.mark.parametrize("msg", MESSAGES, ids=lambda m: m.name)
def test_every_frame_packs_as_cantools_does(msg) -> None:
    lay = FrameLayout(msg)
    assert lay.fast, f"{msg.name}: not a little-endian integer layout"
    rng = np.random.default_rng(msg.frame_id)
    for data in _random_payloads(msg.length, rng, 300):
        want = msg.decode(data, decode_choices=False)
        got = lay.decode(data)
        assert got == want and list(got) == list(want)
        assert [type(v) for v in got.values()] == [type(v) for v in want.values()]
        # ... and back: the decoded values give the payload again, as cantools makes it
        # (bits no signal covers are zero in both)
        assert lay.encode(got) == _reference(msg, want)
        assert lay.decode(lay.encode(got)) == lay.decode(_reference(msg, want))


@pytest.mark.parametrize("msg", MESSAGES, ids=lambda m: m.name)
def test_physical_values_round_as_cantools_does(msg) -> None:
    """Values between two counts, on the half count, at the range ends, ints and bools."""
    lay = layout(msg.name)
    rng = np.random.default_rng(msg.frame_id + 1)
    for _ in range(300):
        values = {}
        for s in msg.signals:
            lo, hi = s.minimum, s.maximum
            kind = rng.integers(0, 5)
            if kind == 0:
                v = float(rng.uniform(lo, hi))
            elif kind == 1:  # on a half count: round() goes to the even raw value
                raw = int(rng.integers(0, max(1, round((hi - lo) / s.scale))))
                v = lo + (raw + 0.5) * s.scale
                v = min(v, hi)
            elif kind == 2:
                v = lo if rng.integers(0, 2) else hi
            elif kind == 3:
                v = int(round(float(rng.uniform(lo, hi))))
            else:
                v = bool(rng.integers(0, 2)) if lo <= 0 and hi >= 1 else lo
            values[s.name] = v
        try:
            want = _reference(msg, values)
        except OverflowError:
            with pytest.raises(OverflowError):
                lay.encode(values)
            continue
        assert lay.encode(values) == want, values


def test_out_of_range_raw_values_fail_loudly() -> None:
    lay = layout("ValveStatus")
    good = {"Spool": 0.5, "Commanded": 1, "BrakePending": 0, "Late": 0, "LastSeq": 7,
            "ActedTime_us": 123}
    assert lay.encode(good) == lay.definition.encode(good, strict=False)
    for signal, value in (("Spool", 2.0), ("Spool", -3.0), ("LastSeq", 256), ("LastSeq", -1)):
        with pytest.raises(OverflowError):
            lay.encode(good | {signal: value})
    with pytest.raises(KeyError):
        lay.encode({k: v for k, v in good.items() if k != "Late"})


def test_wrong_lengths_are_decoded_as_cantools_decodes_them() -> None:
    lay = layout("AngleSamples")
    data = bytes(range(1, 9))
    assert lay.decode(data + b"\x55\x66") == lay.definition.decode(data, decode_choices=False)
    assert lay.decode(bytearray(data)) == lay.decode(data)
    with pytest.raises(DecodeError):
        lay.decode(data[:5])


def test_choice_names_go_through_cantools() -> None:
    msg = next(m for m in MESSAGES if any(s.choices for s in m.signals))
    lay = layout(msg.name)
    values = {s.name: (next(iter(s.choices.values())) if s.choices else s.minimum)
              for s in msg.signals}
    assert lay.encode(values) == _reference(msg, values)


@pytest.mark.parametrize("msg", MESSAGES, ids=lambda m: m.name)
def test_strict_encoding_accepts_and_refuses_as_cantools_does(msg) -> None:
    lay = layout(msg.name)
    rng = np.random.default_rng(msg.frame_id + 2)
    for _ in range(200):
        values = {}
        for s in msg.signals:
            if lay.e2e and s.name == "Crc":  # computed, not given (cantools needs one: any)
                continue
            span = s.maximum - s.minimum
            values[s.name] = float(rng.uniform(s.minimum - 0.05 * span, s.maximum + 0.05 * span))
        if rng.integers(0, 4) == 0:  # a signal missing, or one too many
            if rng.integers(0, 2):
                values.pop(msg.signals[0].name)
            else:
                values["NoSuchSignal"] = 1
        try:
            crc = {"Crc": 0} if lay.e2e else {}
            want = _sealed(msg, msg.encode(values | crc, strict=True))
        except Exception as exc:  # noqa: BLE001 - the same kind of refusal is expected
            with pytest.raises(type(exc)):
                lay.encode_strict(values)
            continue
        assert lay.encode_strict(values) == want


@pytest.mark.parametrize("msg", MESSAGES, ids=lambda m: m.name)
def test_a_packer_is_encode_with_values_in_order(msg) -> None:
    lay = layout(msg.name)
    rng = np.random.default_rng(msg.frame_id + 3)
    for _ in range(50):
        # a protected frame's Crc is computed, never given
        order = tuple(rng.permutation([s.name for s in msg.signals
                                       if not (lay.e2e and s.name == "Crc")]))
        values = {s.name: float(rng.uniform(s.minimum, s.maximum)) for s in msg.signals}
        assert lay.packer(order)(*[values[n] for n in order]) == lay.encode(values)
    with pytest.raises(ValueError):
        lay.packer(tuple(s.name for s in msg.signals[1:]))


@pytest.mark.parametrize("msg", MESSAGES, ids=lambda m: m.name)
def test_an_unpacker_is_decode_of_the_signals_in_order(msg) -> None:
    lay = layout(msg.name)
    rng = np.random.default_rng(msg.frame_id + 5)
    names = [s.name for s in msg.signals]
    for data in _random_payloads(msg.length, rng, 20):
        order = tuple(rng.permutation(names)[:int(rng.integers(1, len(names) + 1))])
        want = lay.decode(data)
        got = lay.unpacker(order)(int.from_bytes(data, "little"))
        assert got == tuple(want[n] for n in order)
        assert [type(v) for v in got] == [type(want[n]) for n in order]
    with pytest.raises(ValueError):
        lay.unpacker(("NoSuchSignal",))
