"""Photoelectric light gates and the light curtain on the ball path (a ball is not metal).

A gate is a plane of light across the path at a distance from the impact line: it is
blocked while any part of the ball is in it (|Y - d| < r). Its terminal stamps each edge
(response time + seeded jitter after the optical event) and sends a GateEdge frame. The
curtain measures where the ball centre crossed its plane: beams every `pitch` along the
bat (X) and across the swing plane (Z); the centre estimate is the middle of the blocked
beams, so it is quantised to half a pitch.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from plc.fieldbus import wrap_us

from ..config.devices import GATE_CHANNELS, CurtainSpec, GateSpec
from ..plant.plant import Flight, Plant, PlantChunk
from .base import INSPECT_LAST, Device
from .codec import saturate

TERMINAL_LATENCY_NS = 50_000


def plane_times(flight: Flight, y_plane: float) -> list[float]:
    """All times (ns) at which the ball centre is at Y = y_plane, within the flight."""
    tr = flight.trajectory
    d = tr.state[:, 1] - y_plane
    idx = np.nonzero(np.sign(d[1:]) != np.sign(d[:-1]))[0]
    out = []
    for i in idx:
        f = d[i] / (d[i] - d[i + 1])
        t = tr.t0_ns + (tr.t_s[i] + f * (tr.t_s[i + 1] - tr.t_s[i])) * 1e9
        if t < flight.until_ns:
            out.append(float(t))
    return out


def beam_centre(centre: float, radius: float, pitch: float) -> float | None:
    """Middle of the beams (at multiples of pitch) a ball of this radius blocks, or None."""
    lo = math.ceil((centre - radius) / pitch)
    hi = math.floor((centre + radius) / pitch)
    if hi < lo:
        return None
    return 0.5 * (lo + hi) * pitch


class GateTerminal(Device):
    """Node GATES: the light gates and the light curtain."""

    node = "GATES"

    def __init__(self, plant: Plant, rng: np.random.Generator, bitrate: int,
                 heartbeat_s: float, gates: list[GateSpec],
                 curtain: CurtainSpec | None) -> None:
        super().__init__(plant, rng, bitrate, heartbeat_s)
        self.gates = gates
        self.curtain = curtain
        self._events: list[tuple[float, str, object]] = []  # (time ns, kind, payload)
        self.crossings: deque[dict] = deque(maxlen=INSPECT_LAST)  # the latest curtain results

    def _schedule(self, flight: Flight) -> None:
        r = self.plant.machine.flight.radius_m
        for g in self.gates:
            for edge_y, level in ((g.distance_m + r, 1), (g.distance_m - r, 0)):
                for t in plane_times(flight, edge_y):
                    blocked = level if flight.trajectory.state[0, 4] < 0 else 1 - level
                    jit = g.jitter_s * float(self.rng.standard_normal())
                    t_out = t + max(g.response_s + jit, 0.0) * 1e9
                    self._events.append((t_out, "gate", (g.channel, blocked, flight, t)))
        if self.curtain is not None:
            for t in plane_times(flight, self.curtain.distance_m):
                self._events.append((t, "curtain", flight))
        self._events.sort(key=lambda e: e[0])

    def _observe(self, chunk: PlantChunk) -> None:
        for f in chunk.new_flights:  # pitches, then hit balls begun since the last chunk
            self._schedule(f)
        while self._events and self._events[0][0] <= chunk.t1_ns:
            t, kind, payload = self._events.pop(0)
            if kind == "gate":
                channel, blocked, flight, t_optical = payload
                if t_optical >= flight.until_ns:
                    continue  # the bat cut the flight before the ball got here
                self.send(round(t) + TERMINAL_LATENCY_NS, "GateEdge", {
                    "Channel": GATE_CHANNELS.index(channel),
                    "Level": blocked,
                    "Seq": self.codec("GateEdge").next_seq(),
                    "EdgeTime_us": wrap_us(round(t)),
                })
            else:
                self._curtain(t, payload)

    def _curtain(self, t: float, flight: Flight) -> None:
        c = self.curtain
        if c is None or t >= flight.until_ns:
            return
        state = flight.trajectory.at(t)
        r = self.plant.machine.flight.radius_m
        pivot = self.plant.pivot_m
        x = beam_centre(state[0] + pivot, r, c.beam_pitch_m)  # from the knob
        z = beam_centre(state[2], r, c.beam_pitch_m)
        valid = x is not None and z is not None
        loc_mm = (x or 0.0) * 1e3
        h_mm = (z or 0.0) * 1e3
        codec = self.codec("CurtainCross")
        loc, loc_sat = saturate(codec.msg, "Location_mm", loc_mm)
        hgt, h_sat = saturate(codec.msg, "Height_mm", h_mm)
        self.crossings.append({"t_ns": t, "location_mm": loc_mm, "height_mm": h_mm,
                               "true_location_mm": (state[0] + pivot) * 1e3,
                               "true_height_mm": state[2] * 1e3})
        self.send(round(t + c.latency_s * 1e9), "CurtainCross", {
            "Location_mm": loc, "Height_mm": hgt, "Valid": int(valid),
            "LocationSat": int(loc_sat), "HeightSat": int(h_sat),
            "Seq": codec.next_seq(), "CrossTime_us": wrap_us(round(t)),
        })

    def _rates(self) -> dict[str, float]:
        rates = {"GateEdge": 200.0} if self.gates else {}
        if self.curtain is not None:
            rates["CurtainCross"] = 20.0
        return rates
