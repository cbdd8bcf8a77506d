"""The scan-cycle runtime: read inputs, run the program, write outputs, watch the time.

One runtime drives one program on one python-can bus. `scan(now_ns)` is a single cycle,
for a caller's clock (lockstep, deterministic: the emulator steps it). `run_realtime`
cycles on the wall clock with absolute deadlines (no drift), the way OpenPLC's loop does
with clock_nanosleep, and keeps scan-time statistics and overruns. The program only sees
the process image, so the same program runs against the emulator, a replayed log or a
real adapter.
"""

from __future__ import annotations

import statistics
import threading
import time
from dataclasses import dataclass, field
from typing import Protocol

import can
from cantools.database.can import Database

from .fieldbus import NMT_OPERATIONAL, database, heartbeat_name
from .image import ProcessImage
from .packing import FrameLayout

MS_NS = 1_000_000


class Program(Protocol):
    """A PLC program: one call per scan over the process image."""

    def scan(self, image: ProcessImage, now_ns: int) -> None:
        """Read image inputs, update state, queue outputs with image.send()."""


@dataclass
class ScanStats:
    """Scan timing of a free-running runtime (ns)."""

    scans: int = 0
    overruns: int = 0  # scans that finished after their deadline
    durations_ns: list[int] = field(default_factory=list)
    lateness_ns: list[int] = field(default_factory=list)  # start time - deadline

    def summary(self) -> dict[str, float]:
        """Mean, median, max scan time and jitter (ms), and the overrun count."""
        if not self.durations_ns:
            return {"scans": 0, "overruns": 0}
        late = self.lateness_ns or [0]
        return {
            "scans": self.scans,
            "overruns": self.overruns,
            "scan_mean_ms": statistics.fmean(self.durations_ns) / MS_NS,
            "scan_median_ms": statistics.median(self.durations_ns) / MS_NS,
            "scan_max_ms": max(self.durations_ns) / MS_NS,
            "jitter_median_ms": statistics.median(late) / MS_NS,
            "jitter_max_ms": max(late) / MS_NS,
        }


class ScanRuntime:
    """Runs a program cyclically on a bus; the PLC node's heartbeat comes from here."""

    def __init__(
        self,
        bus: can.BusABC,
        program: Program,
        scan_ns: int = MS_NS,
        db: Database | None = None,
        heartbeat_ns: int = 100 * MS_NS,
        max_frames_per_scan: int = 10_000,
        watchdog_ns: int = 10 * MS_NS,
    ) -> None:
        if scan_ns <= 0:
            raise ValueError(f"scan time {scan_ns} ns must be > 0")
        self.bus = bus
        self.program = program
        self.scan_ns = scan_ns
        self.db = db or database()
        self.image = ProcessImage(self.db)
        self._layouts: dict[str, FrameLayout] = {}  # the output frames' encoders by name
        self.heartbeat_ns = heartbeat_ns
        self.max_frames = max_frames_per_scan
        self.stats = ScanStats()
        self.watchdog_ns = watchdog_ns
        self._next_heartbeat_ns = 0
        self.sent: int = 0

    def _drain(self) -> list[can.Message]:
        frames: list[can.Message] = []
        recv, room = self.bus.recv, self.max_frames
        while room > 0:
            msg = recv(timeout=0.0)
            if msg is None:
                break
            if not msg.is_error_frame and not msg.is_remote_frame:
                frames.append(msg)
                room -= 1
        return frames

    def _emit(self, name: str, signals: dict, now_ns: int) -> None:
        lay = self._layouts.get(name)
        if lay is None:
            lay = self._layouts[name] = FrameLayout(self.db.get_message_by_name(name))
        spec = lay.definition
        try:
            data = lay.encode_strict(signals)  # = spec.encode(signals, strict=True)
        except Exception as exc:  # noqa: BLE001 - cantools raises several kinds
            # A frame that cannot carry what the program wrote is not sent at all (a
            # clamped or truncated command could move the machine): counted, and the
            # program faults on it next scan (Fault.OUTPUT_INVALID), its safe outputs
            # being constants that always encode.
            self.image.bad_outputs += 1
            self.image.last_bad_output = f"{name} {signals}: {exc}"
            return
        self.bus.send(
            can.Message(
                arbitration_id=spec.frame_id,
                data=data,
                is_extended_id=spec.is_extended_frame,
                timestamp=now_ns * 1e-9,
            )
        )
        self.sent += 1

    def scan(self, now_ns: int) -> None:
        """One scan at controller time now_ns: inputs, program, outputs, heartbeat."""
        self.image.load(self._drain())
        self.program.scan(self.image, now_ns)
        for name, signals in self.image.outputs:
            self._emit(name, signals, now_ns)
        if now_ns >= self._next_heartbeat_ns:
            self._emit(heartbeat_name("PLC"), {"State": NMT_OPERATIONAL}, now_ns)
            self._next_heartbeat_ns = now_ns + self.heartbeat_ns

    def run_realtime(self, duration_s: float | None = None,
                     stop: threading.Event | None = None,
                     epoch_ns: int | None = None) -> ScanStats:
        """Scan on the wall clock with absolute deadlines until duration_s or stop is set.

        epoch_ns: the controller's time zero on CLOCK_MONOTONIC (system-wide on Linux), so
        that processes started apart share one session clock (default: now). The loop
        waits for it when it lies ahead.
        """
        start = time.monotonic_ns() if epoch_ns is None else epoch_ns
        while time.monotonic_ns() < start:
            time.sleep(min(0.01, (start - time.monotonic_ns()) * 1e-9))
        deadline = start
        end = None if duration_s is None else start + int(duration_s * 1e9)
        while (stop is None or not stop.is_set()) and (end is None or deadline < end):
            now = time.monotonic_ns()
            self.stats.lateness_ns.append(max(0, now - deadline))
            self.scan(now - start)
            done = time.monotonic_ns()
            self.stats.durations_ns.append(done - now)
            self.stats.scans += 1
            deadline += self.scan_ns
            if done > deadline:
                self.stats.overruns += 1
                if done - now > self.watchdog_ns:
                    self.image.overruns += 1  # the watchdog: the program faults next scan
                # Skip the missed cycles rather than bursting to catch up.
                missed = (done - deadline) // self.scan_ns + 1
                deadline += missed * self.scan_ns
            wait = deadline - time.monotonic_ns()
            if wait > 0:
                time.sleep(wait * 1e-9)
        return self.stats
