"""CAN bus load from the DBC and each frame's rate, checked against the configured limit.

Each frame's bits on the wire are `plc.fieldbus.frame_bits` of its DBC length. A
classic CAN data frame with an 11-bit identifier and s data bytes has 34 + 8 s bits
exposed to bit stuffing and 13 that are not (CRC delimiter, ACK, EOF, 3 bits of
interframe space). Stuffing inserts at most one bit per 4 after the first, so the worst
case is 47 + 8 s + floor((34 + 8 s - 1) / 4) bits (Davis, Burns, Bril & Lukkien 2007,
"Controller Area Network (CAN) schedulability analysis: refuted, revisited and
revised"), 135 bits for 8 bytes; nominal (no stuffing) is 47 + 8 s, 111 bits.
"""

from __future__ import annotations

from dataclasses import dataclass

from plc import fieldbus
from plc.fieldbus import frame_bits
from solver.errors import BatrigError


class BusLoadError(BatrigError, ValueError):
    """The configured frames do not fit the bus at the configured bitrate and limit."""


@dataclass(frozen=True)
class FrameLoad:
    """One frame's share of the bus."""

    name: str
    frame_id: int
    sender: str
    dlc: int
    rate_hz: float
    bits: int

    @property
    def bits_per_s(self) -> float:
        """Bus time this frame takes (bit/s)."""
        return self.rate_hz * self.bits


@dataclass(frozen=True)
class BusLoad:
    """Every frame of the DBC with its rate, and the total as a fraction of the bitrate."""

    frames: tuple[FrameLoad, ...]
    bitrate: int
    worst_case: bool

    @property
    def load(self) -> float:
        """Fraction of the bitrate in use."""
        return sum(f.bits_per_s for f in self.frames) / self.bitrate


def bus_load(rates: dict[str, float], present_nodes: set[str], bitrate: int,
             worst_case: bool = True) -> BusLoad:
    """Load of every DBC frame: a device's own rate where given, else the DBC's declared
    rate for frames of nodes on the bus (the PLC always is), else 0."""
    out = []
    for m in fieldbus.database().messages:
        sender = m.senders[0] if m.senders else ""
        if m.name in rates:
            rate = rates[m.name]
        elif sender in present_nodes or sender == "PLC":
            rate = fieldbus.rate_hz(m)
        else:
            rate = 0.0
        out.append(FrameLoad(m.name, m.frame_id, sender, m.length, rate,
                             frame_bits(m.length, worst_case)))
    return BusLoad(tuple(sorted(out, key=lambda f: f.frame_id)), bitrate, worst_case)


def check_bus_load(load: BusLoad, max_load: float) -> None:
    """Refuse a configuration whose bus load is above max_load (a fraction)."""
    if load.load > max_load:
        top = max(load.frames, key=lambda f: f.bits_per_s)
        raise BusLoadError(
            f"bus load {load.load:.1%} at {load.bitrate / 1e6:g} Mbit/s exceeds the "
            f"{max_load:.0%} limit ({'worst-case' if load.worst_case else 'nominal'} stuffing;"
            f" largest: {top.name} at {top.rate_hz:g} frames/s)"
        )
