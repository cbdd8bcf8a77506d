"""Benchmark: a lockstep session with full MCAP logging, against the main before issue 14.

Runs the same shots (650-750 mm, 22 m/s swing, 27 m/s pitch, seed 0) twice in one bench
run: in a child process on the old main (bench/baseline.py) and here, `--rounds` times
each, and prints for both the real-time factor (simulated seconds per wall second; median
over the rounds), the process's CPU time (less moved by other load than wall time), where the
wall time goes (plant, solver, bus, PLC, log) and the real-time
factor of everything but the solver and the log (the parts issue 14 gives other work),
with the ratios. Today's run also prints the frame codec's share (measured apart, inside
plant, plc and log) and the process's resident memory every few shots (flat: no leak).
One core: NUMBA_NUM_THREADS=1.

    .venv/bin/python bench/bench_session.py [SHOTS [lockstep|virtual]] [--rounds N] [--alone]

`1000 --alone` is the soak of issue 8 (memory and open files flat, every shot in the log).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import tempfile
import time
from collections import Counter
from itertools import islice
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from baseline import is_child, ratio_line, side_by_side  # noqa: E402

PARTS = ("plant", "solver", "bus", "plc", "log")


def open_fds() -> int:
    """Open file descriptors of this process."""
    return len(os.listdir("/proc/self/fd"))


def rss_mb() -> float:
    """Peak resident memory of this process so far (MB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def codec_cost_us(path: Path, most: int = 100_000) -> float:
    """Median over 5 runs of the time (us) to encode a frame and decode it twice, over the
    log's first `most` frames that the DBC knows (the session's own mix of frames)."""
    from machine.log.read import iter_frames
    from plc.fieldbus import database
    from plc.packing import layout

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


def run_session(shots: int, interface: str, verbose: bool) -> dict:
    """Run `shots` shots with full logging; the figures as a JSON-able dict.

    Only calls that both the old main and today's have: Session(on_frame=rec.can_frame),
    rec.attach_session, Session.shot, rec.shot, Session.timers."""
    from machine.config.machine import load_machine
    from machine.log.read import log_info
    from machine.session.calibrate import calibrate, plc_config
    from machine.session.recorder import open_session_log
    from machine.session.session import Session, ShotPlan
    from solver.ball import load_ball
    from solver.bat import load_bat

    machine = load_machine()
    bat, ball = load_bat("ash"), load_ball("traditional")
    cfg = plc_config(calibrate(machine, bat), machine, bat)
    meta = {"bat": "ash", "ball": "traditional", "machine": "default", "seed": "0"}
    # One shot first, not timed, logged as the timed ones are: numba's kernels (the log's
    # too) compiled or loaded from the cache, every frame's codec built, as in both
    # versions' first shot; a fresh tree's first compile is not timed
    with tempfile.TemporaryDirectory() as tmp:
        rec = open_session_log(Path(tmp), meta, bat, ball, machine, cfg)
        with rec, Session(machine, bat, ball, cfg, seed=1, on_frame=rec.can_frame,
                          interface=interface) as s:
            rec.attach_session(s)
            rec.shot(s, s.shot(1, ShotPlan(700.0, 22.0, 27.0)))
    with tempfile.TemporaryDirectory() as tmp:
        rec = open_session_log(Path(tmp), meta, bat, ball, machine, cfg)
        rtf = []
        invalid: Counter[str] = Counter()  # reason -> shots
        wall0, cpu0 = time.perf_counter(), time.process_time()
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
                if verbose and (i + 1) % max(1, shots // 10) == 0:
                    print(f"  shot {i + 1:4d}: real-time factor {rtf[-1]:5.2f}, "
                          f"peak RSS {rss_mb():7.1f} MB, open files {open_fds()}")
            wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
            sim = s.t_ns * 1e-9
            timers = s.timers.as_dict()
            frames = s.frames
            reloads = len(s.notes)
        out = {"shots": shots, "sim_s": sim, "wall_s": wall, "cpu_s": cpu, "rtf": sim / wall,
               "rtf_shot_median": statistics.median(rtf), "timers": timers, "frames": frames,
               "log_mb": rec.path.stat().st_size / 1e6, "logged": log_info(rec.path)["shots"],
               "valid": shots - sum(invalid.values()), "invalid": dict(invalid),
               "reloads": reloads}
        if verbose:
            out["codec_us"] = codec_cost_us(rec.path)
    return out


def rest_s(r: dict) -> float:
    """Wall time (s) of everything but the solver and the log."""
    return r["wall_s"] - r["timers"]["solver"] - r["timers"]["log"]


def median_run(runs: list[dict]) -> dict:
    """The run whose session real-time factor is the median of the rounds' (odd count: one
    of them; even: the lower middle), with each figure of one run."""
    return sorted(runs, key=lambda r: r["rtf"])[(len(runs) - 1) // 2]


def describe(label: str, r: dict) -> None:
    """Print one version's figures."""
    wall = r["wall_s"]
    print(f"  {label}: {r['shots']} shots, {r['sim_s']:.1f} s simulated in {wall:.1f} s wall: "
          f"real-time factor {r['rtf']:.2f} (median per shot {r['rtf_shot_median']:.2f}); "
          f"without solver and log {r['sim_s'] / rest_s(r):.2f}")
    print("    wall time by part: " + ", ".join(
        f"{k} {r['timers'][k]:.2f} s ({100 * r['timers'][k] / wall:.0f} %)" for k in PARTS))
    print(f"    {r['frames']} frames ({r['frames'] / r['sim_s']:.0f} per simulated s), log "
          f"{r['log_mb']:.1f} MB, {r['logged']} of {r['shots']} shots in the log, {r['valid']} "
          f"valid (feed reloaded {r['reloads']} times)")
    if r["invalid"]:
        print("    not valid: " + ", ".join(f"{n} x {why}" for why, n in r["invalid"].items()))


def main(argv: list[str]) -> None:
    """Parse the arguments, run both versions and print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("shots", nargs="?", type=int, default=20)
    ap.add_argument("interface", nargs="?", default="lockstep", choices=("lockstep", "virtual"))
    ap.add_argument("--rounds", type=int, default=1, help="side-by-side runs, medians quoted")
    ap.add_argument("--alone", action="store_true",
                    help="today's code only, no baseline (the 1000-shot soak)")
    ap.add_argument("--baseline-child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    child_args = [str(args.shots), args.interface]
    if args.alone:
        r = run_session(args.shots, args.interface, True)
        describe("today", r)
        return
    olds, news = [], []
    for k in range(args.rounds):
        verbose = not is_child() and k == args.rounds - 1  # memory lines, codec: once
        old, new = side_by_side(__file__, lambda v=verbose: run_session(
            args.shots, args.interface, v), child_args)
        olds.append(old)
        news.append(new)
    old, new = median_run(olds), median_run(news)
    print(f"bench_session ({args.interface}), {args.rounds} round(s), medians, load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores:")
    describe("before", old)
    describe("after ", new)
    print(ratio_line("session (all parts)", old["wall_s"], new["wall_s"], 3.0))
    print(ratio_line("session, CPU time of this process", old["cpu_s"], new["cpu_s"]))
    print(ratio_line("without solver and log", rest_s(old), rest_s(new)))
    for part in PARTS:
        print(ratio_line(f"  {part}", old["timers"][part], new["timers"][part]))
    if len(olds) > 1:
        print("  real-time factor per round, before: " + ", ".join(f"{r['rtf']:.2f}" for r in olds)
              + "; after: " + ", ".join(f"{r['rtf']:.2f}" for r in news))
    last = news[-1]
    if "codec_us" not in last:  # BATRIG_BENCH_PAIRS > 1: today's runs are children too
        return
    codec_s = last["codec_us"] * 1e-6 * last["frames"]
    print(f"  frame codec today (measured apart on the log's frames: one encode and two "
          f"decodes, the PLC's and the log's, a frame): {last['codec_us']:.2f} us a frame, "
          f"{codec_s:.2f} s ({100 * codec_s / last['wall_s']:.0f} %, inside plant, plc and log)")


if __name__ == "__main__":
    main(sys.argv[1:])
