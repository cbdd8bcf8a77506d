"""The process image: what one scan sees of the bus, and what it wants sent.

Inputs are decoded with the fieldbus DBC. The image keeps the latest value of every
frame and, in arrival order, every frame received since the last scan (edges and
scheduled-command echoes must not be lost between scans). Outputs are the frames the
program asks for in this scan; the runtime encodes and sends them after the program.

An E2E-protected frame (plc/e2e.py: SafetyState, HostCommand, ShotRequest reach the PLC)
enters the image only when it passes its check: a wrong CRC or a counter that did not
advance is counted and left out, and the frames refused in this scan are listed for the
supervisor (N in a row fault E2E_INVALID).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import can
from cantools.database.can import Database
from cantools.database.errors import DecodeError

from .e2e import Receiver
from .packing import FrameLayout


class InFrame:
    """A received frame, decoded: DBC name, physical signals, bus timestamp (s).

    A frame from the bus is decoded when its signals are first read: of the ~3600 frames a
    simulated second brings, the program never looks into some (heartbeats, pressures).
    """

    __slots__ = ("name", "timestamp_s", "_signals", "_layout", "_data")

    def __init__(self, name: str, signals: dict[str, Any] | None, timestamp_s: float,
                 layout: FrameLayout | None = None, data: bytes | bytearray = b"") -> None:
        self.name = name
        self.timestamp_s = timestamp_s
        self._signals = signals
        self._layout = layout
        self._data = data

    @property
    def signals(self) -> dict[str, Any]:
        """Physical values by signal name (DBC order)."""
        if self._signals is None:
            self._signals = self._layout.decode(self._data)  # type: ignore[union-attr]
        return self._signals

    def fields(self, order: tuple[str, ...]) -> tuple[Any, ...]:
        """The values `signals` gives of these signals, in order: of a frame not decoded
        yet, unpacked from its payload without the dict of every signal."""
        lay = self._layout
        if self._signals is None and lay is not None:
            data = self._data  # as long as its layout at least (load() checked)
            word = int.from_bytes(data if len(data) == lay.length else data[:lay.length],
                                  "little")
            return lay.unpacker(order)(word)
        s = self.signals
        return tuple(s[name] for name in order)

    def __repr__(self) -> str:
        return f"InFrame({self.name!r}, {self.signals!r}, {self.timestamp_s!r})"


@dataclass
class ProcessImage:
    """Inputs of the current scan and the outputs it produces."""

    db: Database
    latest: dict[str, InFrame] = field(default_factory=dict)
    received: list[InFrame] = field(default_factory=list)
    outputs: list[tuple[str, dict[str, Any]]] = field(default_factory=list)
    bad_frames: int = 0  # frames not in the DBC, not decoding, or holding unusable values
    last_bad: str = ""
    overruns: int = 0  # scans that missed their deadline (free-running only)
    bad_outputs: int = 0  # output frames that did not encode (not sent)
    last_bad_output: str = ""
    e2e_refused: int = 0  # protected frames that failed their check (in bad_frames too)
    last_e2e: str = ""  # the latest of them, in words
    e2e_now: list[Receiver] = field(default_factory=list)  # checks failed in this scan
    e2e: dict[int, Receiver] = field(default_factory=dict)  # each protected frame's check
    _layouts: dict[int, FrameLayout] = field(default_factory=dict, repr=False)

    def _layout(self, frame_id: int) -> FrameLayout:
        lay = self._layouts.get(frame_id)
        if lay is None:  # first frame of its kind; an unknown id raises KeyError each time
            lay = self._layouts[frame_id] = FrameLayout(self.db.get_message_by_frame_id(frame_id))
        return lay

    def load(self, messages: list[can.Message]) -> None:
        """Decode the frames received since the last scan into the image."""
        self.received = received = []
        self.outputs = []
        if self.e2e_now:
            self.e2e_now = []
        layouts, latest, keep = self._layouts, self.latest, received.append  # ~4 frames a scan
        for msg in messages:
            data = msg.data
            try:
                lay = layouts.get(msg.arbitration_id) or self._layout(msg.arbitration_id)
                if lay.e2e is not None and not self._fresh(lay, data):
                    continue
                if lay.fast and len(data) >= lay.length:
                    # a payload that long always decodes: it is decoded when first read
                    frame = InFrame(lay.name, None, float(msg.timestamp), lay, data)
                else:
                    frame = InFrame(lay.name, lay.decode(data), float(msg.timestamp))
            except (KeyError, ValueError, DecodeError) as exc:
                self.bad_frames += 1
                self.last_bad = f"frame 0x{msg.arbitration_id:03X} [{bytes(data).hex()}]: {exc}"
                continue
            keep(frame)
            latest[lay.name] = frame

    def _fresh(self, lay: FrameLayout, data: bytes | bytearray) -> bool:
        """The E2E check of a protected frame; a refused one is counted and listed."""
        rx = self.e2e.get(lay.frame_id)
        if rx is None:
            rx = self.e2e[lay.frame_id] = Receiver(lay.e2e)  # type: ignore[arg-type]
        status = rx.check(data)
        if status.fresh:
            return True
        self.e2e_refused += 1
        self.bad_frames += 1  # a bad frame too, as one that does not decode
        self.last_bad = self.last_e2e = (f"frame 0x{lay.frame_id:03X} {lay.name} "
                                         f"[{bytes(data).hex()}]: E2E {status.name.lower()}")
        self.e2e_now.append(rx)
        return False

    def reject(self, frame: InFrame, why: str) -> None:
        """Count a frame that decoded but holds a value the program cannot use."""
        self.bad_frames += 1
        self.last_bad = f"{frame.name} {frame.signals}: {why}"

    def value(self, name: str, signal: str, default: Any = None) -> Any:
        """The latest value of one signal, or default if its frame has not been seen."""
        frame = self.latest.get(name)
        return default if frame is None else frame.signals.get(signal, default)

    def events(self, name: str) -> list[InFrame]:
        """Frames of one name received since the last scan, oldest first."""
        return [f for f in self.received if f.name == name]

    def send(self, name: str, signals: dict[str, Any]) -> None:
        """Ask for one frame to be sent at the end of this scan."""
        self.outputs.append((name, signals))
