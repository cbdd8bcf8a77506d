"""Benchmark: the PLC's scan alone, replayed from the frames a lockstep session gave it.

A lockstep session of SHOTS shots (650-750 mm, 22 m/s swing, 27 m/s pitch, seed 0, no log)
is run once and every scan's input frames and time are recorded; the PLC is deterministic
in its inputs, so a fresh program fed the same frames at the same times scans as it did in
the session. The replay is timed `--repeats` times (the minimum is printed: the machine is
shared) for the process image's load and the program's scan apart, per scan in us, and its
outputs are checked against the session's (a replay that drifts is reported, not timed).

    .venv/bin/python bench/bench_plc_scan.py [SHOTS] [--repeats N] [--profile]

--profile prints cProfile's top functions of one replay (cumulative time, plc/ only).
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import sys
import time
from typing import Any

os.environ.setdefault("NUMBA_NUM_THREADS", "1")


def record(shots: int) -> tuple[list[tuple[int, list[Any]]], list[list[tuple[str, dict]]], Any]:
    """Run a session; each scan's (time ns, input frames), its outputs, and the PLC config."""
    from machine.config.machine import load_machine
    from machine.session.calibrate import calibrate, plc_config
    from machine.session.session import Session, ShotPlan
    from solver.ball import load_ball
    from solver.bat import load_bat

    machine = load_machine()
    bat, ball = load_bat("ash"), load_ball("traditional")
    cfg = plc_config(calibrate(machine, bat), machine, bat)
    scans: list[tuple[int, list[Any]]] = []
    outputs: list[list[tuple[str, dict]]] = []
    with Session(machine, bat, ball, cfg, seed=0) as s:
        image, program = s.runtime.image, s.program
        load, scan = image.load, program.scan

        def recording_load(messages: list) -> None:
            scans.append((0, list(messages)))
            load(messages)

        def recording_scan(img: Any, now_ns: int) -> None:
            scans[-1] = (now_ns, scans[-1][1])
            scan(img, now_ns)
            outputs.append(list(img.outputs))

        image.load, program.scan = recording_load, recording_scan
        for i in range(shots):
            s.shot(i + 1, ShotPlan(650.0 + 50.0 * (i % 3), 22.0, 27.0))
    return scans, outputs, cfg


def replay(scans: list[tuple[int, list[Any]]], cfg: Any,
           keep: list | None = None) -> tuple[float, float]:
    """Feed the recorded scans to a fresh program: (load s, scan s) of wall time."""
    from plc.fieldbus import database
    from plc.image import ProcessImage
    from plc.runtime import ScanRuntime
    from plc.sequence import ShotSequence

    program = ShotSequence(cfg)
    image = ProcessImage(database())
    rt = ScanRuntime.__new__(ScanRuntime)  # only its prepare(): every layout built first
    rt.db, rt.image, rt._layouts = database(), image, {}
    rt.prepare()
    t_load = t_scan = 0.0
    clock = time.perf_counter
    for now_ns, messages in scans:
        t0 = clock()
        image.load(messages)
        t1 = clock()
        program.scan(image, now_ns)
        t2 = clock()
        t_load += t1 - t0
        t_scan += t2 - t1
        if keep is not None:
            keep.append(list(image.outputs))
    return t_load, t_scan


def main(argv: list[str]) -> None:
    """Record a session, check one replay against it, time the replays, print per scan."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("shots", nargs="?", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args(argv)
    scans, outputs, cfg = record(args.shots)
    again: list = []
    replay(scans, cfg, again)
    if again != outputs:
        bad = next(i for i, (a, b) in enumerate(zip(again, outputs, strict=True)) if a != b)
        raise SystemExit(f"replay differs from the session at scan {bad}: "
                         f"{again[bad]} != {outputs[bad]}")
    if args.profile:
        prof = cProfile.Profile()
        prof.runcall(replay, scans, cfg)
        pstats.Stats(prof).sort_stats("tottime").print_stats(r"plc/|\{", 30)
        return
    runs = [replay(scans, cfg) for _ in range(args.repeats)]
    n = len(scans)
    load = min(r[0] for r in runs) / n * 1e6
    scan = min(r[1] for r in runs) / n * 1e6
    frames = sum(len(m) for _, m in scans)
    print(f"bench_plc_scan: {args.shots} shots, {n} scans, {frames / n:.1f} frames a scan, "
          f"min of {args.repeats} replays, load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores")
    print(f"  ProcessImage.load {load:6.2f} us a scan; ShotSequence.scan {scan:6.2f} us a scan; "
          f"together {load + scan:6.2f} us")


if __name__ == "__main__":
    main(sys.argv[1:])
