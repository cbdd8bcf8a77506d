"""Benchmark: a lockstep session with full MCAP logging.

Prints the real-time factor (simulated seconds per wall second) per shot and for the
session, where the wall time goes (plant, solver, bus, PLC, log; the frame codec's share,
measured apart, lies inside the first and the last two), and the process's
resident memory every few shots (flat means no leak). One core: NUMBA_NUM_THREADS=1.
Run: make bench, or .venv/bin/python bench/bench_session.py [SHOTS [virtual]]; 1000 shots is the
soak of issue 8 (memory and open files flat, every shot in the log), ~10 min.
"""

from __future__ import annotations

import os
import resource
import statistics
import sys
import tempfile
import time
from collections import Counter
from itertools import islice
from pathlib import Path

from machine.config.machine import load_machine
from machine.log.read import iter_frames, log_info
from machine.session.calibrate import calibrate, plc_config
from machine.session.recorder import open_session_log
from machine.session.session import Session, ShotPlan
from plc.fieldbus import database
from plc.packing import layout
from solver.ball import load_ball
from solver.bat import load_bat


def open_fds() -> int:
    """Open file descriptors of this process."""
    return len(os.listdir("/proc/self/fd"))


def rss_mb() -> float:
    """Peak resident memory of this process so far (MB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def codec_cost_us(path: Path, most: int = 100_000) -> float:
    """Median over 5 runs of the time (us) to encode a frame and decode it twice, over the
    log's first `most` frames that the DBC knows (the session's own mix of frames)."""
    by_id = {m.frame_id: layout(m.name) for m in database().messages}
    frames = [(by_id[msg.arbitration_id], bytes(msg.data))
              for msg in islice(iter_frames(path), most) if msg.arbitration_id in by_id]
    values = [(lay, lay.decode(data)) for lay, data in frames]
    runs = []
    for _ in range(5):
        t0 = time.perf_counter()
        for lay, v in values:
            data = lay.encode(v)
            lay.decode(data)
            lay.decode(data)
        runs.append((time.perf_counter() - t0) / max(1, len(values)) * 1e6)
    return statistics.median(runs)


def main(shots: int = 20, interface: str = "lockstep") -> None:
    """Run `shots` shots at 650-750 mm and print the figures (on `interface`: lockstep, or
    python-can's virtual bus with its copy of every frame for every receiver)."""
    machine = load_machine()
    bat, ball = load_bat("ash"), load_ball("traditional")
    cfg = plc_config(calibrate(machine, bat), machine, bat)
    meta = {"bat": "ash", "ball": "traditional", "machine": "default", "seed": "0"}
    with tempfile.TemporaryDirectory() as tmp:
        rec = open_session_log(Path(tmp), meta, bat, ball, machine, cfg)
        rtf = []
        invalid: Counter[str] = Counter()  # reason -> shots
        wall0 = time.perf_counter()
        with rec, Session(machine, bat, ball, cfg, seed=0, on_frame=rec.can_frame,
                            interface=interface) as s:
            rec.attach_session(s)
            for i in range(shots):
                t0, w0 = s.t_ns, time.perf_counter()
                o = s.shot(i + 1, ShotPlan(650.0 + 50.0 * (i % 3), 22.0, 27.0))
                rec.shot(s, o)
                d = o.as_dict()
                if not d["valid"]:
                    invalid[d["reason"]] += 1
                rtf.append((s.t_ns - t0) * 1e-9 / (time.perf_counter() - w0))
                if (i + 1) % max(1, shots // 10) == 0:
                    print(f"  shot {i + 1:4d}: real-time factor {rtf[-1]:5.2f}, "
                          f"peak RSS {rss_mb():7.1f} MB, open files {open_fds()}")
            wall = time.perf_counter() - wall0
            sim = s.t_ns * 1e-9
            timers = s.timers.as_dict()
            frames = s.frames
        size = rec.path.stat().st_size
        logged = log_info(rec.path)["shots"]
        codec_us = codec_cost_us(rec.path)
    print(f"bench_session ({interface}): {shots} shots, {sim:.1f} s simulated in "
          f"{wall:.1f} s wall: real-time factor {sim / wall:.2f} "
          f"(median per shot {statistics.median(rtf):.2f})")
    print("  wall time by part: " + ", ".join(f"{k} {v:.2f} s ({100 * v / wall:.0f} %)"
                                             for k, v in timers.items()))
    codec_s = codec_us * 1e-6 * frames
    print(f"  frame codec (measured apart on the log's frames: one encode and two decodes, "
          f"the PLC's and the log's, a frame): {codec_us:.2f} us a frame, {codec_s:.2f} s "
          f"({100 * codec_s / wall:.0f} %, inside plant, plc and log above)")
    print(f"  {frames} frames ({frames / sim:.0f} per simulated s), log {size / 1e6:.1f} MB, "
          f"{logged} of {shots} shots in the log, {shots - sum(invalid.values())} valid "
          f"(feed reloaded {len(s.notes)} times)")
    if invalid:
        print("  not valid: " + ", ".join(f"{n} x {why}" for why, n in invalid.most_common()))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20, *sys.argv[2:3])
