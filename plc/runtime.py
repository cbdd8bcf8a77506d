"""The scan-cycle runtime: read inputs, run the program, write outputs, watch the time.

One runtime drives one program on one python-can bus. `scan(now_ns)` is a single cycle,
for a caller's clock (lockstep, deterministic: the emulator steps it). `run_realtime`
cycles on the wall clock with absolute deadlines (no drift), the way OpenPLC's loop does
with clock_nanosleep, and keeps scan-time statistics and overruns. The program only sees
the process image, so the same program runs against the emulator, a replayed log or a
real adapter.

On the wall clock the first scans must be as quick as the rest: `prepare()` builds every
frame's encoder and decoder before the epoch (a FrameLayout compiles Python source, ~0.5
ms each: built lazily, the first frames of ~30 kinds made the first scans overrun), and
the loop keeps the garbage collector to its idle time (plc.gcslack).
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import can
from cantools.database.can import Database, Message

from .errors import PlcNotReadyError
from .fieldbus import NMT_OPERATIONAL, database, heartbeat_name
from .gcslack import SlackCollector
from .histogram import Histogram
from .image import ProcessImage
from .packing import FrameLayout
from .rtpolicy import realtime
from .units import MS_NS

# A real-time scan starts this long after its cycle instant: the field frames of the
# instant have arrived by then (see run_realtime), and the commands it sends reach the
# machine before the next instant.
DEFAULT_PHASE_NS = 500_000


class Program(Protocol):
    """A PLC program: one call per scan over the process image."""

    def scan(self, image: ProcessImage, now_ns: int) -> None:
        """Read image inputs, update state, queue outputs with image.send()."""


@dataclass
class ScanStats:
    """Scan timing of a free-running runtime, in fixed-size histograms (ns, 1 us buckets
    below 64 us, 1/32 of the value above: see plc.histogram)."""

    scans: int = 0
    overruns: int = 0  # scans that finished after their deadline
    skipped: int = 0  # cycles left out after overruns (not caught up), within the run
    watchdog_trips: int = 0  # scans longer than the watchdog (the program faults on them)
    durations: Histogram = field(default_factory=Histogram)
    lateness: Histogram = field(default_factory=Histogram)  # start time - deadline
    gc: SlackCollector = field(default_factory=SlackCollector)
    watchdog_ns: int = 0
    policy: dict[str, Any] = field(default_factory=dict)  # what rtpolicy was granted
    ready_before_epoch_ns: int | None = None  # set-up's margin, when an epoch was given
    ready_ns: int = 0  # CLOCK_MONOTONIC when the loop was ready to start

    def summary(self) -> dict[str, Any]:
        """Scan time and jitter (ms: p50, p99, max, mean), overruns, GC, watchdog, policy."""
        out: dict[str, Any] = {"scans": self.scans, "overruns": self.overruns,
                               "skipped": self.skipped,
                               "watchdog_trips": self.watchdog_trips,
                               "watchdog_ms": self.watchdog_ns / MS_NS}
        if self.durations.count:
            d, late = self.durations, self.lateness
            out |= {
                "scan_mean_ms": d.mean() / MS_NS,
                "scan_median_ms": d.percentile(50) / MS_NS,
                "scan_max_ms": float(d.max) / MS_NS,  # type: ignore[arg-type]
                "jitter_median_ms": late.percentile(50) / MS_NS,
                "jitter_max_ms": float(late.max) / MS_NS,  # type: ignore[arg-type]
            } | d.summary_ms("scan") | late.summary_ms("jitter")
        if self.ready_before_epoch_ns is not None:
            out["ready_before_epoch_ms"] = self.ready_before_epoch_ns / MS_NS
        return out | self.gc.summary() | {"rt_policy": self.policy}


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
        if not watchdog_ns >= scan_ns:
            raise ValueError(f"watchdog {watchdog_ns} ns must be at least the scan time "
                             f"{scan_ns} ns")
        self.bus = bus
        self.program = program
        self.scan_ns = scan_ns
        self.db = db or database()
        self.image = ProcessImage(self.db)
        self._layouts: dict[str, FrameLayout] = {}  # the output frames' encoders by name
        self.heartbeat_ns = heartbeat_ns
        self.max_frames = max_frames_per_scan
        self.watchdog_ns = watchdog_ns
        self.stats = ScanStats(watchdog_ns=watchdog_ns)
        self._next_heartbeat_ns = 0
        self.sent: int = 0
        # recv_batch(most) -> up to `most` frames at once, where the bus offers it (the
        # lockstep bus does); any BusABC is read with recv()
        self._recv_batch = getattr(bus, "recv_batch", None)

    def prepare(self, layouts: dict[str, FrameLayout] | None = None) -> dict[str, FrameLayout]:
        """Build and exercise every frame's encoder and decoder now, not in the first scans.

        layouts: those another runtime on the same database prepared (shared, not rebuilt).
        Returns this runtime's layouts by frame name; a second call returns them again.
        """
        if layouts is None and len(self._layouts) == len(self.db.messages):
            return self._layouts
        for msg in self.db.messages:
            lay = (layouts or {}).get(msg.name) or FrameLayout(msg)
            self._layouts[msg.name] = lay
            self.image._layouts[msg.frame_id] = lay
            _exercise(lay)
        return self._layouts

    def _drain(self) -> list[can.Message]:
        frames: list[can.Message] = []
        room = self.max_frames
        batch = self._recv_batch
        if batch is not None:  # the bus's optional fast path: the same frames, one call
            frames = batch(room)
            full = len(frames) == room
            frames = [m for m in frames if not m.is_error_frame and not m.is_remote_frame]
            if not full:
                return frames
            room -= len(frames)  # error or remote frames among the oldest: read on for them
        recv = self.bus.recv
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
                     epoch_ns: int | None = None, rt: bool = False,
                     phase_ns: int = 0) -> ScanStats:
        """Scan on the wall clock with absolute deadlines until duration_s or stop is set.

        epoch_ns: the controller's time zero on CLOCK_MONOTONIC (system-wide on Linux), so
        that processes started apart share one session clock (default: now). The loop
        waits for it when it lies ahead; PlcNotReadyError when it has passed before the
        set-up (prepare(), garbage frozen) is done. rt: ask for a real-time policy
        (plc.rtpolicy) while the loop runs; what was granted is in the stats.

        The controller's time in a scan is its cycle instant k * scan_ns (as a PLC task's
        clock counts cycles), not the wall time the scan happened to start at, so a scan's
        decisions do not depend on its jitter and a replay of its log in lockstep meets the
        same instants. phase_ns: each scan starts this long after its instant, for the
        field frames of that instant to be in (the emulated machine steps on the instants
        and sends within a fraction of a millisecond: DEFAULT_PHASE_NS).
        """
        if not 0 <= phase_ns < self.scan_ns:
            raise ValueError(f"scan phase {phase_ns} ns must lie in [0, {self.scan_ns}) ns")
        self.prepare()  # done already, if the caller did it (and rehearsed) before
        collector = self.stats.gc
        with collector.deferred_collection(), realtime(rt) as granted:
            self.stats.policy = granted.as_dict()
            ready = self.stats.ready_ns = time.monotonic_ns()
            if epoch_ns is not None and ready >= epoch_ns:
                raise PlcNotReadyError(
                    f"not ready at the epoch: set-up done {(ready - epoch_ns) * 1e-6:.1f} ms "
                    "after --epoch-ns; give an epoch further ahead")
            if epoch_ns is not None:
                self.stats.ready_before_epoch_ns = epoch_ns - ready
            start = ready if epoch_ns is None else epoch_ns
            # stop (Ctrl-C) is honoured while waiting: a far epoch is not waited out
            while (left := start - time.monotonic_ns()) > 0 and not (stop and stop.is_set()):
                time.sleep(min(0.01, left * 1e-9))
            if stop is None or not stop.is_set():
                self._loop(start, duration_s, stop, phase_ns)
        return self.stats

    def _loop(self, start: int, duration_s: float | None, stop: threading.Event | None,
              phase_ns: int) -> None:
        stats, collector = self.stats, self.stats.gc
        start += phase_ns  # wall times below are the scans' starts; controller time is not
        # The first scan is the first cycle's end, at one scan time, as in a lockstep run.
        deadline = start + self.scan_ns
        while (left := deadline - time.monotonic_ns()) > 0:
            time.sleep(left * 1e-9)
        end = None if duration_s is None else start + int(duration_s * 1e9)
        while (stop is None or not stop.is_set()) and (end is None or deadline < end):
            now = time.monotonic_ns()
            stats.lateness.record(now - deadline)
            self.scan(deadline - start)
            done = time.monotonic_ns()
            stats.durations.record(done - now)
            stats.scans += 1
            deadline += self.scan_ns
            if done > deadline:
                stats.overruns += 1
                if done - now > self.watchdog_ns:
                    stats.watchdog_trips += 1
                    self.image.overruns += 1  # the watchdog: the program faults next scan
                # Skip the missed cycles rather than bursting to catch up; those before
                # the run's end are counted, so scans + skipped is every cycle of the run.
                missed = (done - deadline) // self.scan_ns + 1
                stats.skipped += missed if end is None else max(
                    0, min(missed, -(-(end - deadline) // self.scan_ns)))
                deadline += missed * self.scan_ns
            collector.collect_in_slack(deadline - time.monotonic_ns())
            wait = deadline - time.monotonic_ns()
            if wait > 0:
                time.sleep(wait * 1e-9)


def _probe_values(msg: Message) -> dict[str, float]:
    """A value for every signal that its frame can carry: 0, or the nearest of its range."""
    out = {}
    for sig in msg.signals:
        lo = -math.inf if sig.minimum is None else sig.minimum
        hi = math.inf if sig.maximum is None else sig.maximum
        out[sig.name] = min(max(0, lo), hi)
    return out


def _exercise(lay: FrameLayout) -> None:
    """Encode and decode one frame of the layout: every path the loop uses runs once."""
    values = _probe_values(lay.definition)
    data = lay.encode_strict(values)
    lay.encode(values)
    lay.decode(data)
    lay.decode(bytes(data) + b"\0")  # a longer payload: cut to the frame's length
    # and the refusals: a short payload (cantools decodes and raises), an output that
    # cannot be encoded (cantools raises; the program faults OUTPUT_INVALID)
    for refused in (lambda: lay.decode(data[:-1]), lambda: lay.encode_strict({})):
        try:
            refused()
        except Exception:  # noqa: BLE001, S110 - cantools raises several kinds, all expected
            pass
