"""Inductive proximity switches at bat angles on a timestamping input terminal.

Each switch sees a steel flag on the bat hub covering [start, end]: its output turns on
inside that sector and off only beyond the hysteresis outside it. The output changes one
switching delay (plus seeded jitter) after the flag crosses; the terminal stamps that
edge to the microsecond and sends a SwitchEdge frame (change of state) one latency later,
so the PLC can time on the edge, not on the scan that saw it.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from plc.config import SWITCH_CHANNELS
from plc.fieldbus import wrap_us

from ..config.devices import SwitchSpec
from ..plant import drive_kernel as k
from ..plant.plant import Plant, PlantChunk
from .base import INSPECT_LAST, Device
from .switch_kernel import value_range

TERMINAL_LATENCY_NS = 50_000  # input terminal: edge to frame ready


class SwitchTerminal(Device):
    """Node SWITCHES: every proximity switch of the machine as one channel of a terminal."""

    node = "SWITCHES"

    def __init__(self, plant: Plant, rng: np.random.Generator, bitrate: int,
                 heartbeat_s: float, specs: list[SwitchSpec],
                 status_hz: float = 10.0) -> None:
        super().__init__(plant, rng, bitrate, heartbeat_s)
        self.specs = sorted(specs, key=lambda s: SWITCH_CHANNELS.index(s.channel))
        th0 = plant.drive.angle_rad
        self.level = {s.channel: bool(s.start_rad <= th0 <= s.end_rad) for s in self.specs}
        self.output = dict(self.level)  # levels after the switching delay
        self._pending: list[tuple[int, str, bool]] = []  # (output time ns, channel, level)
        # the latest edges sent (time, channel, level), for inspection
        self.edges: deque[tuple[int, str, bool]] = deque(maxlen=INSPECT_LAST)
        self._t_prev: int | None = None
        self._th_prev = th0
        self._status_ns = round(1e9 / status_hz)
        # each flag's sector, and its edges with the hysteresis (as _edges computes them)
        self._bounds = [(s, s.channel, s.start_rad, s.end_rad, s.start_rad - s.hysteresis_rad,
                         s.end_rad + s.hysteresis_rad) for s in self.specs]
        self._status_next = 0
        self._quiet = self._quiet_box(th0)

    def _observe(self, chunk: PlantChunk) -> None:
        t = chunk.drive.t_ns
        if t.size:
            # Most chunks move the bat across no flag edge (at rest, most of a shot): the
            # trace is searched only for switches whose edge lies within its range.
            lo, hi, last = value_range(chunk.drive.rows, k.C_TH)
            q_ge, q_gt, q_le, q_lt = self._quiet
            if lo >= q_ge and lo > q_gt and hi <= q_le and hi < q_lt:
                near = []  # inside the quiet box: no switch's edge is in reach (NaN fails)
            elif lo != lo or hi != hi:  # NaN in the trace: let _edges look
                near = self.specs
            else:  # an edge needs an angle past the flag (out of it, when on) or on it (off)
                level = self.level
                near = [s for s, ch, on_lo, on_hi, off_lo, off_hi in self._bounds
                        if ((lo < off_lo or hi > off_hi) if level[ch]
                            else (hi >= on_lo and lo <= on_hi))]
            if near:
                t_prev = chunk.t0_ns if self._t_prev is None else self._t_prev
                tt = np.concatenate(([t_prev], t)).astype(float)
                th = np.concatenate(([self._th_prev], chunk.drive.col(k.C_TH)))
                for s in near:
                    self._edges(s, tt, th)
            self._t_prev, self._th_prev = int(t[-1]), last
            if near or lo < q_ge or lo <= q_gt or hi > q_le or hi >= q_lt:
                self._quiet = self._quiet_box(self._th_prev)
        if self._pending:  # an edge switching (a few a swing)
            self._send_edges(chunk.t1_ns)
        while self._status_next <= chunk.t1_ns:
            self.send(self._status_next, "SwitchStates",
                      {"States": self._states(), "Seq": self.codec("SwitchStates").next_seq()})
            self._status_next += self._status_ns

    def _quiet_box(self, th: float) -> tuple[float, float, float, float]:
        """(ge, gt, le, lt): a chunk whose angles lie in lo..hi with lo >= ge, lo > gt,
        hi <= le and hi < lt brings no switch an edge, at the levels now and the bat at th
        (rad): inside every flag that is on (within its hysteresis), on th's side of every
        flag that is off. An empty box (nothing passes) when th is on a flag that is off."""
        inf = math.inf
        ge, gt, le, lt = -inf, -inf, inf, inf
        for _, ch, on_lo, on_hi, off_lo, off_hi in self._bounds:
            if self.level[ch]:  # _observe's test (lo < off_lo or hi > off_hi) never holds
                ge, le = max(ge, off_lo), min(le, off_hi)
            elif th < on_lo:  # ... nor (hi >= on_lo and lo <= on_hi)
                lt = min(lt, on_lo)
            elif th > on_hi:
                gt = max(gt, on_hi)
            else:
                return inf, inf, -inf, -inf
        return ge, gt, le, lt

    def _send_edges(self, t1_ns: int) -> None:
        """Queue the SwitchEdge of every output that has switched by t1_ns."""
        self._pending.sort()
        while self._pending and self._pending[0][0] <= t1_ns:
            t_out, ch, lvl = self._pending.pop(0)
            self.output[ch] = lvl
            self.edges.append((t_out, ch, lvl))
            self.send(t_out + TERMINAL_LATENCY_NS, "SwitchEdge", {
                "Channel": SWITCH_CHANNELS.index(ch),
                "Level": int(lvl),
                "States": self._states(),
                "Seq": self.codec("SwitchEdge").next_seq(),
                "EdgeTime_us": wrap_us(t_out),
            })

    def _states(self) -> int:
        return sum(1 << SWITCH_CHANNELS.index(c) for c, lvl in self.output.items() if lvl)

    def _edges(self, s: SwitchSpec, tt: np.ndarray, th: np.ndarray) -> None:
        """Find the flag's crossings in the sub-step trace (interpolated) and schedule edges."""
        i = 0
        n = th.shape[0]
        while i < n - 1:
            if self.level[s.channel]:
                out = (th[i + 1:] < s.start_rad - s.hysteresis_rad) | (
                    th[i + 1:] > s.end_rad + s.hysteresis_rad)
            else:
                out = (th[i + 1:] >= s.start_rad) & (th[i + 1:] <= s.end_rad)
            hit = np.nonzero(out)[0]
            if hit.size == 0:
                return
            j = i + 1 + int(hit[0])
            a, b = th[j - 1], th[j]
            if self.level[s.channel]:
                edge = s.start_rad - s.hysteresis_rad if b < a else s.end_rad + s.hysteresis_rad
            else:
                edge = s.start_rad if b > a else s.end_rad
            f = 0.0 if b == a else min(max((edge - a) / (b - a), 0.0), 1.0)
            t_cross = tt[j - 1] + f * (tt[j] - tt[j - 1])
            self.level[s.channel] = not self.level[s.channel]
            delay = s.delay_s + s.jitter_s * float(self.rng.standard_normal())
            self._pending.append((round(t_cross + max(delay, 0.0) * 1e9), s.channel,
                                  self.level[s.channel]))
            i = j

    def _rates(self) -> dict[str, float]:
        # a swing gives about 2 edges per switch; the worst case the budget carries is the
        # DBC's sustained rate, a chattering switch limited by the switch's own frequency
        return {"SwitchEdge": 200.0, "SwitchStates": 1e9 / self._status_ns}
