"""Sampled sensors: amplifier bandwidth, noise, ADC quantisation (the DBC scale), saturation.

The physical signal comes from the plant's sub-step trace; a second-order Butterworth
low-pass at the amplifier's bandwidth runs on that trace; samples are taken on the
device's own clock (k / f_s), seeded Gaussian noise is added, and the frame goes out one
latency after its newest sample. Values outside a signal's DBC range are clamped and
flagged in the frame's saturation bit. The signal chain up to the samples, and the frames
of a sensor whose frame holds only samples, run in one numba call a chunk for all of a
rig's sampled sensors (SensorBank, sampling_kernel); the frames of a sensor that adds
other values (`extra`) are made here.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from plc.packing import IDENTITY, LINEAR, FrameLayout
from solver.butterworth import lowpass_biquad, step_state

from ..config.devices import AnalogSpec
from ..plant.plant import Plant, PlantChunk
from . import sampling_kernel as sk
from .base import Device
from .codec import limits
from .message import data_frame


@dataclass(frozen=True)
class Source:
    """Where a channel's physical signal comes from, at the chunk's sub-steps.

    A drive trace column as column * scale + offset (drive_kernel.C_*), a pitcher trace
    column as column / scale (pitcher_kernel.T_*), or a plant value read once a chunk.
    """

    kind: int
    column: int = 0
    scale: float = 1.0
    offset: float = 0.0
    value: Callable[[], float] | None = None


def drive_column(column: int, scale: float = 1.0, offset: float = 0.0) -> Source:
    """A drive trace column, times scale, plus offset."""
    return Source(sk.SRC_DRIVE, column, scale, offset)


def pitcher_column(column: int, divisor: float) -> Source:
    """A pitcher trace column over divisor."""
    return Source(sk.SRC_PITCHER, column, divisor)


def constant(value: Callable[[], float]) -> Source:
    """A value of the plant, read at each chunk and held over it."""
    return Source(sk.SRC_CONSTANT, value=value)


@dataclass(frozen=True)
class Slot:
    """Where one sample goes in a frame: value signal, its saturation flag, channel, index."""

    signal: str
    sat: str
    channel: int
    sample: int


NOISE_BLOCK = 4096  # normals drawn at a time for each sensor
KERNEL_BITS = 53  # the longest signal the kernel packs: its plan and raw values are exact floats


def kernel_packs(layout: FrameLayout) -> bool:
    """True when sampling_kernel.pack_signal packs every signal of the frame as it encodes."""
    return layout.fast and all(p.kind in (IDENTITY, LINEAR) and p.length <= KERNEL_BITS
                               for p in layout.plans.values())


def plan_rows(layout: FrameLayout, names: list[str]) -> np.ndarray:
    """The kernel's plan (len(names), sampling_kernel.N_PLAN) of these signals of a frame."""
    rows = [(p.kind, p.scale, p.offset, p.start, p.mask, p.raw_lo, p.raw_hi)
            for p in (layout.plans[name] for name in names)]
    return np.array(rows, dtype=float).reshape(-1, sk.N_PLAN)


class SensorBank:
    """The sampled sensors of one rig, conditioned together: one kernel call a chunk.

    Each sensor's channels are rows of the bank's arrays; the first sensor to observe a
    chunk runs the kernel for all (reading the plant's constants then: no device changes
    the plant while the devices observe a chunk), each takes its own samples from it.
    """

    def __init__(self) -> None:
        self.sensors: list[SampledSensor] = []
        self.chunk: PlantChunk | None = None  # the chunk last conditioned
        self._ready = False

    def add(self, sensor: SampledSensor) -> tuple[int, int, int]:
        """Register a sensor: its index and its channels' rows (start, stop)."""
        if self._ready:
            raise ValueError("a sensor bank takes no sensor after its first chunk")
        c0 = sum(len(s.sources) for s in self.sensors)
        self.sensors.append(sensor)
        return len(self.sensors) - 1, c0, c0 + len(sensor.sources)

    def _build(self) -> None:
        rows, filt = [], []
        for i, sen in enumerate(self.sensors):
            for c, src in enumerate(sen.sources):
                rows.append([src.kind, src.column, src.scale, src.offset, i, sen.filtered,
                             sen.spec.noise, c])
                filt.append(sen.filt)
        self.chan = np.array(rows, dtype=float).reshape(-1, sk.N_CHAN)
        self.filt = np.array(filt, dtype=float).reshape(-1, 3, 3)
        self.values = np.zeros(self.chan.shape[0])
        self.state = np.zeros((self.chan.shape[0], sk.N_STATE))
        self.clock = np.zeros((len(self.sensors), sk.N_CLOCK), dtype=np.int64)
        self.clock[:, sk.CL_PERIOD] = [sen.period_ns for sen in self.sensors]
        self.clock[:, sk.CL_CHANNELS] = [len(sen.sources) for sen in self.sensors]
        # Each sensor's noise, drawn ahead from its generator (only the noise uses it): a
        # generator gives the same normals in one draw of n as in draws adding up to n.
        self.noise = np.array([sen.rng.standard_normal(NOISE_BLOCK) for sen in self.sensors])
        self.noise = self.noise.reshape(len(self.sensors), NOISE_BLOCK)
        self.counts = np.zeros(len(self.sensors), dtype=np.int64)
        self.constants = [(row, src.value) for row, src in enumerate(
            src for sen in self.sensors for src in sen.sources) if src.kind == sk.SRC_CONSTANT]
        self._min_period = int(self.clock[:, sk.CL_PERIOD].min())
        self._out: np.ndarray = np.empty((self.chan.shape[0], 0))
        self._build_frames()
        # what the kernel reports back (sample_chunk: the per-sensor blocks, the earliest
        # next sample, the furthest cursor, the frames made), read in one tolist(): sensor
        # i's entry of block sk.RP_* at report[sk.RP_* S + i]
        self._report = np.zeros(sk.N_REPORT * len(self.sensors) + 3, dtype=np.int64)
        self.report: list[int] = [0] * (sk.N_REPORT * len(self.sensors))
        self._min_next, self._max_cursor = 0, 0
        self._max_channels = int(self.clock[:, sk.CL_CHANNELS].max())
        self._ready = True

    def _build_frames(self) -> None:
        """The kernel's frame plan of the sensors it frames (SampledSensor.framed)."""
        self.frame = np.zeros((len(self.sensors), sk.N_FRAME), dtype=np.int64)
        self.frame[:, sk.FR_SEQ] = -1
        slots: list[list[float]] = []
        plans: list[np.ndarray] = []
        self.plan_names: list[str] = []  # plan row -> "Frame.Signal", for errors
        for i, sen in enumerate(self.sensors):
            self.frame[i, sk.FR_ROW0] = sen.rows[0]
            if not sen.framed:
                continue
            codec = sen.codec(sen.frame_name)
            lay = codec.layout
            names = [sig.name for sig in lay.definition.signals]
            row = {name: len(self.plan_names) + j for j, name in enumerate(names)}
            plans.append(plan_rows(lay, names))
            self.plan_names += [f"{lay.name}.{name}" for name in names]
            self.frame[i, [sk.FR_PER, sk.FR_SEQ, sk.FR_SEQ_MOD, sk.FR_LATENCY, sk.FR_SLOT0,
                           sk.FR_SLOTS, sk.FR_SEQ_NEXT]] = (
                sen.per_frame, row.get("Seq", -1), codec.seq_modulus, sen.latency_ns,
                len(slots), len(sen.slots), codec.seq)
            slots += [[sen.rows[0] + s.channel, s.sample, *limits(lay.definition, s.signal),
                       row[s.signal], row[s.sat]] for s in sen.slots]
        self.slots = np.array(slots, dtype=float).reshape(-1, sk.N_SLOT)
        self.plan = np.concatenate([np.empty((0, sk.N_PLAN)), *plans])
        per = max([sen.per_frame for sen in self.sensors if sen.framed], default=1)
        self.held = np.zeros((self.chan.shape[0], per))  # samples short of a frame
        self._frames_room(0)

    def _frames_room(self, most: int) -> None:
        """Room for `most` frames of each sensor: their words and ready times (ns)."""
        self._words = np.empty((len(self.sensors), most), dtype=np.int64)  # the kernel's
        self.words = self._words.view(np.uint64)  # the same bits, bit 63 not a sign
        self.ready = np.empty((len(self.sensors), most), dtype=np.int64)
        # the frames again, a row each (sampling_kernel.FL_*), as unsigned: a word's bits
        self._flat = np.empty((len(self.sensors) * most, sk.N_FLAT), dtype=np.int64)
        self.flat = self._flat.view(np.uint64)

    def _draw_noise(self, most: int) -> None:
        """Refill the streams: each its unread rest, then fresh normals, to one width with
        room for `most` samples of every sensor (rare: NOISE_BLOCK lasts seconds)."""
        cursors = self.clock[:, sk.CL_CURSOR].tolist()
        rests = [self.noise[s, c:] for s, c in enumerate(cursors)]
        width = max(NOISE_BLOCK, self._max_channels * most, *(r.shape[0] for r in rests))
        self.noise = np.array([np.concatenate((r, sen.rng.standard_normal(width - r.shape[0])))
                               for sen, r in zip(self.sensors, rests, strict=True)])
        self.clock[:, sk.CL_CURSOR] = 0
        self._max_cursor = 0

    def run(self, chunk: PlantChunk) -> None:
        """Condition every sensor's channels over the chunk (once a chunk)."""
        if chunk is self.chunk:
            return
        self.chunk = chunk
        if not self._ready:
            self._build()
        for k, value in self.constants:
            self.values[k] = value()
        # no sensor takes more samples than the earliest clock ticks up to the chunk's end
        most = max(0, (chunk.t1_ns - self._min_next) // self._min_period + 1)
        if self._out.shape[1] < most:  # a frame a sample at most
            self._out = np.empty((self.chan.shape[0], most))
            self._frames_room(most)
        self.out = self._out
        if self._max_cursor + self._max_channels * most > self.noise.shape[1]:
            self._draw_noise(most)
        err = sk.sample_chunk(chunk.drive.rows, chunk.pitcher.rows, chunk.drive.t_ns,
                              int(chunk.t0_ns), self.chan, self.values, self.filt, self.state,
                              self.clock, self.noise, self.counts, self.out, self._report,
                              self.frame, self.slots, self.plan, self.held, self._words,
                              self.ready, self._flat)
        if err:  # as the encoder raises (a value within its DBC range never does this)
            raise OverflowError(f"{self.plan_names[err - 1]}: raw value out of its bits")
        self.report = report = self._report.tolist()  # the blocks read by offset, not cut
        self._min_next, self._max_cursor, rows = report[sk.N_REPORT * len(self.sensors):]
        if rows:
            self._send_framed(rows)

    def _send_framed(self, rows: int) -> None:
        """Queue the frames the kernel made of this chunk's samples (its first `rows` rows
        of flat, sensor after sensor), every framed sensor's at once (each in its own
        outbox order: a frame's place in the bus order is its time, identifier and device,
        whichever sensor is queued first): Device.send_data of each frame word (the payload
        as a little-endian integer) at its ready time, written out in one loop (~2700
        frames a simulated second)."""
        # Rows unpacked by position, (sensor, word, ready): the kernel's FL_SENSOR, FL_WORD,
        # FL_READY order (0, 1, 2), cheaper in this loop than indexing by name. Read through
        # the uint64 view (a frame word needs all 64 bits): ready times are never negative.
        flat = self.flat[:rows].tolist()
        report, sensors = self.report, self.sensors
        n = len(sensors)
        made, seq_next = sk.RP_FRAMES * n, sk.RP_SEQ_NEXT * n  # those blocks' offsets
        push, frame = heapq.heappush, data_frame
        start = 0
        while start < rows:
            i = flat[start][0]
            stop = start + report[made + i]  # its frames made in this chunk
            sen = sensors[i]
            sen._codec.seq = report[seq_next + i]  # the kernel counted the frames on
            box, index, count = sen._outbox, sen._index, sen._count
            fid, dlc, bit_ns = sen._frame_format
            for _, word, t in flat[start:stop] if start or stop < rows else flat:
                t += bit_ns  # as Codec.message
                push(box, (t, fid, index, count,
                           frame(t * 1e-9, fid, dlc, word.to_bytes(dlc, "little"))))
                count += 1
            sen._count = count
            start = stop


class SampledSensor(Device):
    """A sensor node sending `samples_per_frame` samples of each of its channels per frame."""

    def __init__(self, plant: Plant, rng: np.random.Generator, bitrate: int,
                 heartbeat_s: float, *, node: str, spec: AnalogSpec,
                 frame: str, sources: list[Source], slots: list[Slot], samples_per_frame: int,
                 dt_s: float, extra: Callable[[], dict[str, float]] | None = None,
                 bank: SensorBank | None = None) -> None:
        self.node = node
        super().__init__(plant, rng, bitrate, heartbeat_s)
        self.spec = spec
        self.frame_name = frame
        self.sources = sources
        self.slots = slots
        self.per_frame = samples_per_frame
        self.extra = extra
        self.period_ns = round(1e9 / spec.sample_hz)
        self.latency_ns = round(spec.latency_s * 1e9)
        self._buf: list[list[float]] = []  # one [channel values] per sample
        self.filt = np.zeros((3, 3))  # the amplifier's biquad: b, a, step_state(b, a)
        nyq = 0.5 / dt_s
        self.filtered = 0.0 < spec.bandwidth_hz < 0.9 * nyq
        if self.filtered:
            b, a = lowpass_biquad(spec.bandwidth_hz, 2.0 * nyq)
            self.filt[0], self.filt[1], self.filt[2, :2] = b, a, step_state(b, a)
        self.bank = bank if bank is not None else SensorBank()
        self._index, *self.rows = self.bank.add(self)
        self._codec = codec = self.codec(frame)
        # what a frame of it needs (_send_framed): identifier, length, one bit's time
        self._frame_format = (codec.layout.frame_id, codec.layout.length, codec.bit_time_ns)
        self._seq = any(sig.name == "Seq" for sig in codec.msg.signals)
        self._slots = [(s.signal, s.sat, s.channel, s.sample, *limits(codec.msg, s.signal))
                       for s in slots]
        self._pack = None  # the frame's packer, made at the first frame (knowing extra's keys)
        self._extra_keys: tuple[str, ...] = ()
        # frames of samples only are made in the bank's kernel; with extra values, in _emit
        # (and only when Seq and the slots are all of the frame's signals: the kernel packs
        # no other, where the packer refuses a frame without every signal)
        carried = {"Seq"} if self._seq else set()
        carried |= {name for s in slots for name in (s.signal, s.sat)}
        self.framed = (extra is None and kernel_packs(codec.layout)
                       and carried == {sig.name for sig in codec.msg.signals})

    def _observe(self, chunk: PlantChunk) -> None:
        if chunk.t1_ns == chunk.t0_ns:
            return  # no sub-step
        bank = self.bank
        if bank.chunk is not chunk:  # the first sensor to see the chunk runs the bank,
            bank.run(chunk)  # which queues the frames of every sensor framed in its kernel
        if self.framed:
            return
        n = len(bank.sensors)
        m = bank.report[sk.RP_SAMPLES * n + self._index]  # its samples in this chunk
        if m == 0:
            return
        vals = bank.out[self.rows[0]:self.rows[1], :m]  # with their noise
        nxt = bank.report[sk.RP_FIRST * n + self._index]  # the first one's time
        # every per_frame samples make a frame, stamped with its newest (sample j of these)
        held = len(self._buf)
        samples = self._buf + vals.T.tolist()
        per = self.per_frame
        full = len(samples) // per
        for f in range(full):
            j = (f + 1) * per - held - 1
            self._emit(nxt + j * self.period_ns, samples[f * per:(f + 1) * per])
        self._buf = samples[full * per:]

    def _emit(self, t_last_ns: int, samples: list[list[float]]) -> None:
        codec = self._codec
        values: list[float] = []  # in the packer's order: Seq, the extra signals, the slots'
        if self._seq:
            values.append(codec.next_seq())
        if self.extra is not None:
            extra = self.extra()
            if self._pack is None:
                self._extra_keys = tuple(extra)
            values += [extra[k] for k in self._extra_keys]
        for _, _, channel, sample, lo, hi in self._slots:
            v = samples[sample][channel]
            # codec.clamp(lo, hi, v), written out (four to twelve a frame)
            if v < lo:
                values += (lo, 1)
            elif v > hi:
                values += (hi, 1)
            elif v != v:  # NaN: a broken sensor reads at the bottom of its range, flagged
                values += (lo, 1)
            else:
                values += (v, 0)
        if self._pack is None:
            order = (("Seq",) if self._seq else ()) + self._extra_keys + tuple(
                name for s in self._slots for name in s[:2])
            self._pack = codec.layout.packer(order)
        self.send_data(codec, t_last_ns + self.latency_ns, self._pack(*values))

    def _rates(self) -> dict[str, float]:
        return {self.frame_name: self.spec.sample_hz / self.per_frame}
