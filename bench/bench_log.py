"""Logging throughput: the session's MCAP log against python-can's BLF writer, same frames.

The frames are the bus of a running machine: every DBC frame at its declared rate
(`BatrigRateHz`, ~4160 frames/s, ~60 % torque and angle samples), values encoded with
cantools. The MCAP log writes each frame raw on /can/frames and decoded on
/can/<FrameName>, flushes a chunk per simulated second (a shot) and finishes the file;
BLF writes the raw frames only. Also shown: the same MCAP log through the public
`Writer.add_message` instead of batrig's fast path. Medians of REPEATS runs.

    .venv/bin/python bench/bench_log.py [SECONDS]
"""

from __future__ import annotations

import random
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import can

from machine.log.writer import SessionLog
from plc.fieldbus import database, rate_hz

REPEATS = 5
NS_PER_S = 1_000_000_000


def bus_frames(seconds: int, seed: int = 1) -> list[tuple[int, can.Message, str]]:
    """(t_ns, frame, sender) of `seconds` of bus traffic at the DBC's declared rates."""
    rng = random.Random(seed)
    out = []
    for m in database().messages:
        period_ns = int(NS_PER_S / rate_hz(m))
        phase = rng.randrange(period_ns)
        for t_ns in range(phase, seconds * NS_PER_S, period_ns):
            values = {}
            for s in m.signals:
                lo = -(1 << (s.length - 1)) if s.is_signed else 0
                hi = (1 << (s.length - 1)) - 1 if s.is_signed else (1 << s.length) - 1
                values[s.name] = rng.randint(lo, hi) * s.scale + s.offset
            msg = can.Message(timestamp=t_ns / 1e9, arbitration_id=m.frame_id,
                              is_extended_id=False, data=m.encode(values, strict=False))
            out.append((t_ns, msg, m.senders[0]))
    out.sort(key=lambda f: f[0])
    return out


def run_mcap(frames: list[tuple[int, can.Message, str]], path: Path, fast: bool = True) -> float:
    t0 = time.perf_counter()
    with SessionLog(path, {"bench": "log"}, {}, overwrite=True, fast=fast) as log:
        next_flush = NS_PER_S
        for t_ns, msg, sender in frames:
            if t_ns >= next_flush:
                log.flush()
                next_flush += NS_PER_S
            log.can_frame(t_ns, msg, sender)
    return time.perf_counter() - t0


def run_blf(frames: list[tuple[int, can.Message, str]], path: Path) -> float:
    t0 = time.perf_counter()
    writer = can.BLFWriter(path)
    for _, msg, _ in frames:
        writer.on_message_received(msg)
    writer.stop()
    return time.perf_counter() - t0


def median_time(fn: Callable[[], float]) -> float:
    return statistics.median(fn() for _ in range(REPEATS))


def main() -> None:
    seconds = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    frames = bus_frames(seconds)
    samples = sum(1 for _, m, _ in frames if m.arbitration_id in (0x190, 0x191))
    print(f"{len(frames)} frames over {seconds} s of bus ({len(frames) / seconds:.0f}/s, "
          f"{samples / len(frames):.0%} torque/angle samples); median of {REPEATS} runs")
    with tempfile.TemporaryDirectory() as tmp:
        mcap_path, blf_path = Path(tmp) / "bench.mcap", Path(tmp) / "bench.blf"
        results = [("MCAP, batrig (raw + decoded)", median_time(lambda: run_mcap(frames,
                                                                                 mcap_path)),
                    mcap_path)]
        slow = median_time(lambda: run_mcap(frames, mcap_path, fast=False))
        results.append(("MCAP, Writer.add_message", slow, mcap_path))
        results.append(("BLF, can.BLFWriter (raw)", median_time(lambda: run_blf(frames,
                                                                               blf_path)),
                        blf_path))
        for name, dt, path in results:
            per = dt / len(frames)
            print(f"{name:30s} {len(frames) / dt:9.0f} frames/s  {per * 1e6:5.2f} us/frame  "
                  f"{path.stat().st_size / 1e6:6.2f} MB  (real-time budget at RTF 10 on "
                  f"this bus: {per * len(frames) / seconds * 10:.0%} of one core)")


if __name__ == "__main__":
    main()
