"""The bank kernel's frames are the Python encoder's, to the bit (sampling_kernel.frame_samples).

pack_signal against FrameLayout.packer on half counts, range ends, NaN, infinities and raw
values outside their bits; frame_samples against codec.clamp, Codec.next_seq and the
packer on samples held across chunks; a raw value that does not fit fails loudly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from machine.config.machine import load_machine
from machine.devices import sampling_kernel as sk
from machine.devices.codec import Codec, clamp, limits
from machine.devices.sampled import SampledSensor, kernel_packs, plan_rows
from machine.rig.rig import Rig
from plc.packing import layout
from solver.bat import load_bat

FRAMES = ("TorqueSamples", "AngleSamples", "Pressures", "WheelSpeeds")
CHECK = settings(max_examples=300, deadline=None, database=None, derandomize=True)


def _values(signal, inside: bool = False) -> st.SearchStrategy[float]:
    """Physical values of a signal: its half counts, its range ends and just past them,
    anything in and well around its range, NaN and the infinities (inside: only those in
    its DBC range)."""
    lo, hi, scale = signal.minimum, signal.maximum, signal.scale
    counts = round((hi - lo) / scale)
    if inside:
        return st.one_of(st.integers(0, counts - 1).map(lambda k: lo + (k + 0.5) * scale),
                         st.integers(0, counts).map(lambda k: min(hi, lo + k * scale)),
                         st.sampled_from([lo, hi]), st.floats(lo, hi))
    return st.one_of(
        st.integers(-2, counts + 2).map(lambda k: lo + (k + 0.5) * scale),
        st.integers(-2, counts + 2).map(lambda k: lo + k * scale),
        st.sampled_from([lo, hi, lo - scale / 2, hi + scale / 2, math.nextafter(hi, math.inf),
                         math.nextafter(lo, -math.inf), -0.0]),
        st.floats(lo - (hi - lo), hi + (hi - lo)),
        st.sampled_from([math.nan, math.inf, -math.inf, 1e300, -1e300]),
    )


def _packed(name: str, values: dict[str, float]) -> int | None:
    """The payload of packer(*values) as an int, None where the packer refuses."""
    try:
        return int.from_bytes(layout(name).packer(tuple(values))(*values.values()), "little")
    except (OverflowError, ValueError):  # a raw value out of its bits; round(NaN)
        return None


def _kernel_word(name: str, values: dict[str, float]) -> int | None:
    """The same word of sampling_kernel.pack_signal's bits, None where one does not fit."""
    plan = plan_rows(layout(name), list(values))
    word = 0
    for p, v in enumerate(values.values()):
        bits, ok = sk.pack_signal(plan, p, v)
        if not ok:
            return None
        word |= bits
    return word & (1 << 64) - 1


@pytest.mark.parametrize("name", FRAMES)
def test_the_kernel_packs_each_signal_as_the_packer(name: str) -> None:
    """One signal at any value, the others at raw 0 (their offset): refused or the same."""
    lay = layout(name)
    assert kernel_packs(lay)
    zero = {n: p.offset for n, p in lay.plans.items()}

    @CHECK
    @given(st.data())
    def check(data: st.DataObject) -> None:
        signal = data.draw(st.sampled_from(lay.definition.signals))
        values = zero | {signal.name: data.draw(_values(signal))}
        assert _kernel_word(name, values) == _packed(name, values), values

    check()


@pytest.mark.parametrize("name", FRAMES)
def test_the_kernel_packs_whole_frames_as_the_packer(name: str) -> None:
    signals = layout(name).definition.signals

    @CHECK
    @given(st.fixed_dictionaries({s.name: _values(s, inside=True) for s in signals}))
    def check(values: dict[str, float]) -> None:
        word = _packed(name, values)
        assert word is not None and _kernel_word(name, values) == word, values

    check()


@pytest.fixture(scope="module")
def bank():
    """The sensor bank of a rig, built (one chunk run), its framed sensors by frame."""
    rig = Rig(load_machine(), load_bat("ash"), seed=1)
    rig.step_to(1_000_000)
    sensors = {d.frame_name: d for d in rig.devices if isinstance(d, SampledSensor)}
    assert all(sensors[name].framed for name in FRAMES)
    assert not any(s.framed for s in sensors.values() if s.extra is not None)
    return sensors["TorqueSamples"].bank, sensors


def _reference(sensor: SampledSensor, samples: np.ndarray, seq: int) -> list[tuple[int, int]]:
    """(word, sample index of the newest) of each whole frame of samples (C, n): _emit's way."""
    codec = Codec(sensor.frame_name)
    codec.seq = seq
    msg = codec.msg
    out = []
    per = sensor.per_frame
    for f in range(samples.shape[1] // per):
        values: dict[str, float] = {}
        if codec.seq_modulus:
            values["Seq"] = codec.next_seq()
        for s in sensor.slots:
            v, flag = clamp(*limits(msg, s.signal), float(samples[s.channel, f * per + s.sample]))
            values[s.signal], values[s.sat] = v, int(flag)
        word = _packed(sensor.frame_name, values)
        assert word is not None
        out.append((word, (f + 1) * per - 1))
    return out


@pytest.mark.parametrize("name", FRAMES)
def test_the_kernel_frames_samples_as_emit_does(bank, name: str) -> None:
    bank, sensors = bank
    sensor = sensors[name]
    s, (k0, k1) = sensor._index, sensor.rows
    lay = layout(name)
    slot = lay.definition.get_signal_by_name(sensor.slots[0].signal)
    chunks = st.lists(st.lists(_values(slot), min_size=k1 - k0, max_size=k1 - k0),
                      max_size=9)

    @CHECK
    @given(st.lists(chunks, min_size=1, max_size=4), st.integers(0, 300))
    def check(pieces: list[list[list[float]]], seq: int) -> None:
        frame, held = bank.frame.copy(), np.zeros_like(bank.held)
        clock = bank.clock.copy()
        seq %= sensor.codec(name).seq_modulus
        frame[s, sk.FR_HELD], frame[s, sk.FR_SEQ_NEXT] = 0, seq
        got: list[tuple[int, int]] = []
        taken = 0
        for piece in pieces:  # one chunk's samples, (m, C)
            m = len(piece)
            out = np.zeros((bank.chan.shape[0], max(1, m)))
            out[k0:k1, :m] = np.array(piece, dtype=float).reshape(m, k1 - k0).T
            words = np.zeros((clock.shape[0], max(1, m)), dtype=np.int64)
            ready = np.zeros_like(words)
            clock[s, sk.CL_NEXT] = 1_000 + taken * clock[s, sk.CL_PERIOD]
            assert sk.frame_samples(s, m, out, clock, frame, bank.slots, bank.plan, held,
                                    words, ready) == 0
            n = frame[s, sk.FR_FRAMES]
            got += [(w, (t - 1_000 - sensor.latency_ns) // clock[s, sk.CL_PERIOD])
                    for w, t in zip(words.view(np.uint64)[s, :n].tolist(),
                                    ready[s, :n].tolist(), strict=True)]
            taken += m
        samples = np.array([v for piece in pieces for v in piece], dtype=float)
        want = _reference(sensor, samples.reshape(-1, k1 - k0).T, seq)
        assert got == want
        assert frame[s, sk.FR_HELD] == taken % sensor.per_frame

    check()


def test_a_raw_value_out_of_its_bits_fails_loudly() -> None:
    rig = Rig(load_machine(), load_bat("ash"), seed=1)
    rig.step_to(1_000_000)
    bank = next(d for d in rig.devices if isinstance(d, SampledSensor)).bank
    p = bank.plan_names.index("TorqueSamples.Torque2")
    bank.plan[p, sk.PL_RAW_LO] = bank.plan[p, sk.PL_RAW_HI] = 1e9  # no raw value fits
    with pytest.raises(OverflowError, match="TorqueSamples.Torque2"):
        rig.step_to(5_000_000)


def test_a_frame_with_a_signal_no_slot_fills_is_not_framed_in_the_kernel() -> None:
    # The kernel packs Seq and the slots only; a frame with any other signal is left to the
    # packer, which refuses it (every signal once) instead of sending that signal as 0.
    rig = Rig(load_machine(), load_bat("ash"), seed=1)
    torque = next(d for d in rig.devices if getattr(d, "frame_name", "") == "TorqueSamples")
    three = SampledSensor(rig.plant, np.random.default_rng(0), 1_000_000, 0.1, node="TORQUE",
                          spec=torque.spec, frame="TorqueSamples", sources=torque.sources,
                          slots=torque.slots[:3], samples_per_frame=4,
                          dt_s=rig.plant.dt_ns * 1e-9)
    assert torque.framed and not three.framed
