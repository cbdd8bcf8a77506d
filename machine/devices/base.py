"""The field device base: an outbox of timestamped frames, a heartbeat, seeded noise."""

from __future__ import annotations

import heapq
import zlib
from abc import ABC, abstractmethod

import can
import numpy as np

from plc import fieldbus
from plc.e2e import Receiver
from plc.packing import layout

from ..plant.plant import Plant, PlantChunk
from .codec import Codec, limits

INSPECT_LAST = 256  # records a device keeps for inspection (edges, releases): recent shots'


def device_rng(seed: int, key: str) -> np.random.Generator:
    """A generator of its own for each device, stable across runs for one seed."""
    return np.random.default_rng([seed, zlib.crc32(key.encode())])


class Device(ABC):
    """One CAN node of the machine (or one channel group of a node's terminal)."""

    node: str = ""

    def __init__(self, plant: Plant, rng: np.random.Generator, bitrate: int,
                 heartbeat_s: float, heartbeat: bool = True) -> None:
        self.plant = plant
        self.rng = rng
        self.bitrate = bitrate
        # (time ns, id, device index, count, frame): a heap, this device's own or one its
        # rig shares among all its devices (share_outbox)
        self._outbox: list[tuple[int, int, int, int, can.Message]] = []
        self._index = 0
        self._count = 0
        self._hb = Codec(fieldbus.heartbeat_name(self.node), bitrate) if heartbeat else None
        self._hb_period_ns = round(heartbeat_s * 1e9)
        self._hb_next = 0
        self._codecs: dict[str, Codec] = {}
        self.rejected = 0  # command frames for this node it could not act on
        self.last_rejected = ""  # why the latest was refused, in words
        self.e2e_refused = 0  # of those, the ones that failed the E2E check
        self.e2e_checks: dict[str, Receiver] = {}  # the check of each protected command frame

    # -- what a session calls -------------------------------------------------------------
    def before(self, t_ns: int) -> None:  # noqa: B027 - a hook most devices leave empty
        """Act on commands due before the plant advances to t_ns (default: nothing)."""

    def observe(self, chunk: PlantChunk) -> None:
        """Sample what the plant did over the chunk; emit the heartbeat."""
        if self._hb is not None and self._hb_next <= chunk.t1_ns:
            self._heartbeats(chunk.t1_ns)
        self._observe(chunk)

    def poll(self, t_ns: int) -> list[can.Message]:
        """Frames this device has put on the bus by t_ns, oldest first (of a shared outbox:
        every device's, in time and identifier order)."""
        out = []
        while self._outbox and self._outbox[0][0] <= t_ns:
            out.append(heapq.heappop(self._outbox)[4])
        return out

    def share_outbox(self, outbox: list, index: int) -> None:
        """Queue frames in `outbox`, a heap shared with other devices; `index` orders this
        device's frames among theirs at equal time and identifier."""
        outbox.extend(self._outbox)
        heapq.heapify(outbox)
        self._outbox, self._index = outbox, index

    def handle(self, msg: can.Message) -> bool:
        """Take a command frame addressed to this device; False when it is not for it."""
        return False

    def frame_rates(self) -> dict[str, float]:
        """Sustained rate (frames/s) of each frame this device sends."""
        rates = self._rates()
        if self._hb is not None:
            rates[self._hb.name] = 1e9 / self._hb_period_ns
        return rates

    def command(self, name: str, msg: can.Message) -> dict[str, float] | None:
        """The signals of command frame `name`, or None (counted in `rejected`) when its
        payload is shorter than the DBC's, fails the E2E check (a wrong CRC, a counter that
        did not advance: counted in `e2e_refused` too) or a value is outside the signal's
        DBC range.

        A node's firmware refuses such a frame and keeps its last command: it does not act
        on a garbled, forged or stale one (nor fall over), and the PLC sees from the status
        that it did not.
        """
        lay = layout(name)
        data = msg.data
        if len(data) < lay.length:
            return self._refuse(f"{name} with {len(data)} data bytes ({lay.length} needed)")
        if lay.e2e is not None:
            rx = self.e2e_checks.get(name)
            if rx is None:
                rx = self.e2e_checks[name] = Receiver(lay.e2e)
            status = rx.check(data)
            if not status.fresh:
                self.e2e_refused += 1
                return self._refuse(f"{name} fails the E2E check: {status.name.lower()}")
        values = lay.decode(data)
        for signal, lo, hi, slack in _ranges(name):
            if not lo - slack <= values[signal] <= hi + slack:
                return self._refuse(f"{name}.{signal} = {values[signal]:g} "
                                    f"(allowed {lo:g} to {hi:g})")
        return values

    def _refuse(self, why: str) -> None:
        self.rejected += 1
        self.last_rejected = why

    # -- for subclasses -------------------------------------------------------------------
    @abstractmethod
    def _observe(self, chunk: PlantChunk) -> None:
        """Sample the plant over the chunk and queue frames."""

    @abstractmethod
    def _rates(self) -> dict[str, float]:
        """Sustained rates of the device's own frames."""

    def codec(self, name: str) -> Codec:
        """The (cached) encoder of one of this device's frames."""
        if name not in self._codecs:
            self._codecs[name] = Codec(name, self.bitrate)
        return self._codecs[name]

    def send(self, ready_ns: int, name: str, values: dict[str, float]) -> None:
        """Queue a frame that is ready at ready_ns (it completes one frame time later)."""
        self.send_frame(self.codec(name), ready_ns, values)

    def send_frame(self, codec: Codec, ready_ns: int, values: dict[str, float]) -> None:
        """send() with the frame's codec at hand."""
        self._queue(*codec.frame(ready_ns, values))

    def send_data(self, codec: Codec, ready_ns: int, data: bytes) -> None:
        """send() of a payload already packed (Codec.layout.packer)."""
        self._queue(*codec.message(ready_ns, data))

    def _queue(self, t: int, msg: can.Message) -> None:
        heapq.heappush(self._outbox, (t, msg.arbitration_id, self._index, self._count, msg))
        self._count += 1

    def _heartbeats(self, t_ns: int) -> None:
        if self._hb is None:
            return
        while self._hb_next <= t_ns:
            state = fieldbus.NMT_BOOT_UP if self._hb_next == 0 else fieldbus.NMT_OPERATIONAL
            self.send(self._hb_next, self._hb.name, {"State": state})
            self._hb_next += self._hb_period_ns


_RANGES: dict[str, list[tuple[str, float, float, float]]] = {}


def _ranges(name: str) -> list[tuple[str, float, float, float]]:
    """(signal, minimum, maximum, slack) of each signal of a DBC message (cached); the slack,
    a millionth of a count, for a raw value at a range end that scales a rounding outside."""
    if name not in _RANGES:
        msg = fieldbus.message(name)
        _RANGES[name] = [(sig.name, *limits(msg, sig.name), 1e-6 * abs(sig.scale))
                         for sig in msg.signals]
    return _RANGES[name]


_NOW = fieldbus.choices("ValveCmd", "Mode")["now"]  # FeedCmd's and BrakeCmd's tables match


def act_time_ns(stamp_us: int, mode: int, now_ns: int) -> tuple[int, bool]:
    """When a scheduled command acts (ns) and whether it came late (its time already past)."""
    if mode == _NOW:
        return now_ns, False
    t = fieldbus.unwrap_us(stamp_us, now_ns)
    return (now_ns, True) if t < now_ns else (t, False)
