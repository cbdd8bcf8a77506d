"""Benchmark: the study sweeps, today's code beside the main before issue 14 (bench/baseline.py).

Measured in each version: the full fig8 at the default mesh on 2 local workers (the sweep on
started workers, and with the workers' start); the old fig8's curves alone (ash, reinforced,
aluminum and the ash and aluminum rigid limits: the ~200 impacts issue 14 quotes) through
sweeps.location_curves, which both versions have; then the whole `batrig study all
--workers 2` in a fresh process without a cache and again from the cache. Printed: both
versions, the speed-up and issue 14's targets (fig8's 200 impacts 4x, study all 3x without
the cache and 4x from it); `study all` must also stay under 10 minutes on 2 cores.

Today's fig8 adds the aluminum-tapered bat and both aluminum bats' ring and beam-only
barrels (issue 16): twice the old fig8's impacts, so its whole time is not the issue's
figure. Its CLI has no option that leaves bats out (--bat only adds one), hence the old
curves through the library call.

Run: make bench (or .venv/bin/python bench/bench_studies.py [--repeats N] [--cold-repeats N]).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from baseline import ratio_line, side_by_side

import machine
from machine.studies import fig8
from machine.studies.common import StudyContext, impact_maker
from machine.studies.points import ImpactPoint, WallPoint, evaluate
from machine.studies.runner import Runner
from machine.studies.settings import StudySettings
from machine.studies.sweeps import location_curves
from solver.ball import load_ball
from solver.bat import load_bat

TARGET_FIG8 = 4.0
# The old main's fig8 (63519e9): these bats, and the rigid limits of two of them.
PAPER_FIG8_BATS = ("ash", "reinforced", "aluminum")
PAPER_FIG8_RIGID = ("ash", "aluminum")
PAPER_FIG8_RIGID_SCALE = 100.0
TARGET_ALL_COLD = 3.0
TARGET_ALL_WARM = 4.0
LIMIT_ALL_S = 600.0
# `python -P -c`: the version's own machine package (the baseline's through PYTHONPATH, not
# the current directory's), as `batrig` would run it.
CLI = [sys.executable, "-P", "-c", "from machine.cli.main import main; main()"]


def fig8_once(workers: int) -> tuple[float, float, int]:
    """(workers' start s, fig8 sweep s, points computed) on a fresh runner without a cache."""
    with Runner(workers) as runner:
        t0 = time.perf_counter()
        # Start the pool (spawn, imports, numba's cached kernels) on points fig8 does not use.
        runner.run([WallPoint(load_ball("traditional"), 20.0 + i, "default")
                    for i in range(workers)])
        t1 = time.perf_counter()
        fig8.run(StudyContext(StudySettings(), runner))
        t2 = time.perf_counter()
        return t1 - t0, t2 - t1, runner.stats.computed - workers


def paper_fig8_once(workers: int) -> tuple[float, int]:
    """(sweep s, points computed) of the old fig8's curves on started workers, no cache."""
    s = StudySettings()
    ball = load_ball("traditional")
    bats = {n: load_bat(n) for n in PAPER_FIG8_BATS}
    makers = {n: impact_maker(b, ball, s.swing_speed_m_s, s.pitch_speed_m_s, s.mesh)
              for n, b in bats.items()}
    makers.update({f"{n} (rigid limit)": impact_maker(
        bats[n].with_stiffness_scale(PAPER_FIG8_RIGID_SCALE), ball, s.swing_speed_m_s,
        s.pitch_speed_m_s, s.mesh) for n in PAPER_FIG8_RIGID})
    with Runner(workers) as runner:
        runner.run([WallPoint(ball, 20.0 + i, "default") for i in range(workers)])
        t0 = time.perf_counter()
        location_curves(runner, makers, s.locations_mm, "hit_speed_mps", "max")
        return time.perf_counter() - t0, runner.stats.computed - workers


def study_all(out: Path, cache: Path) -> tuple[float, dict]:
    """Wall time (s) of `batrig study all --workers 2` in a fresh process, and its run summary."""
    t0 = time.perf_counter()
    done = subprocess.run([*CLI, "study", "all", "--out", str(out), "--cache", str(cache),
                           "--workers", "2", "--json"], check=True, capture_output=True,
                          text=True, cwd=out.parent)
    return time.perf_counter() - t0, json.loads(done.stdout)["run"]


def measure(repeats: int, cold_repeats: int) -> dict:
    """This version's figures (s, medians)."""
    # numba's on-disk cache of this version's kernels, written once before any timing.
    ball = load_ball("traditional")
    evaluate(ImpactPoint(load_bat("ash"), ball, 0.7, 22.0, 27.0, "coarse"))
    evaluate(WallPoint(ball, 20.0, "coarse"))
    runs = [fig8_once(2) for _ in range(repeats)]
    paper = [paper_fig8_once(2) for _ in range(repeats)]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        cold = [study_all(root / "out", root / f"cache{i}") for i in range(cold_repeats)]
        warm = [study_all(root / "out", root / "cache0") for _ in range(repeats)]
    return {
        "code": str(Path(machine.__file__).resolve().parent.parent),
        "fig8_start_s": statistics.median(r[0] for r in runs),
        "fig8_s": statistics.median(r[1] for r in runs),
        "fig8_with_start_s": statistics.median(r[0] + r[1] for r in runs),
        "fig8_points": runs[0][2],
        "paper_fig8_s": statistics.median(r[0] for r in paper),
        "paper_fig8_points": paper[0][1],
        "all_cold_s": statistics.median(c[0] for c in cold),
        "all_warm_s": statistics.median(w[0] for w in warm),
        "all_computed": cold[0][1]["computed"],
        "all_from_cache": warm[0][1]["from_cache"],
    }


def main() -> None:
    """Print the study benchmark's figures, before and after."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cold-repeats", type=int, default=1)
    args, _ = parser.parse_known_args()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    old, new = side_by_side(__file__, lambda: measure(args.repeats, args.cold_repeats),
                            ["--repeats", str(args.repeats), "--cold-repeats",
                             str(args.cold_repeats)])
    # Other work on the machine takes cores from the pool: say how busy it was.
    print(f"bench_studies: fig8 at the default mesh (450:800:10 mm, {new['fig8_points']} "
          f"impacts) on 2 workers, medians of {args.repeats}; study all medians of "
          f"{args.cold_repeats} without and {args.repeats} from the cache ({os.cpu_count()} "
          f"cores, load average {load:.2f} at the start)")
    print(f"  before: {old['code']}\n  after:  {new['code']}")
    print(ratio_line(f"fig8's old curves ({new['paper_fig8_points']} impacts), 2 workers",
                     old["paper_fig8_s"], new["paper_fig8_s"], TARGET_FIG8))
    print(ratio_line("fig8, 2 workers, sweep", old["fig8_s"], new["fig8_s"]))
    print(ratio_line("fig8, 2 workers, with workers' start", old["fig8_with_start_s"],
                     new["fig8_with_start_s"]))
    print(ratio_line("workers' start (2)", old["fig8_start_s"], new["fig8_start_s"]))
    print(ratio_line(f"study all, no cache ({new['all_computed']} impacts)", old["all_cold_s"],
                     new["all_cold_s"], TARGET_ALL_COLD))
    print(ratio_line(f"study all, from the cache ({new['all_from_cache']})", old["all_warm_s"],
                     new["all_warm_s"], TARGET_ALL_WARM))
    # The studies grew since the old main (fig8 shows a second aluminum bat, study all has
    # new studies), so the whole times above compare different work. Time per impact
    # compares like with like, but spreads study all's fixed costs (start-up, drawing) over
    # more impacts on the new side, which flatters it: no target is judged on it.
    print(f"  impacts: fig8 {old['fig8_points']} before, {new['fig8_points']} after; fig8's old "
          f"curves {old['paper_fig8_points']} before, {new['paper_fig8_points']} after; study "
          f"all {old['all_computed']} before, {new['all_computed']} after")
    print(ratio_line("fig8 per impact", old["fig8_s"] / old["fig8_points"],
                     new["fig8_s"] / new["fig8_points"]))
    print(ratio_line("study all, no cache, per impact", old["all_cold_s"] / old["all_computed"],
                     new["all_cold_s"] / new["all_computed"]))
    ok = new["all_cold_s"] < LIMIT_ALL_S
    print(f"  study all without a cache under {LIMIT_ALL_S:.0f} s: {'met' if ok else 'MISSED'}")
    print("  " + json.dumps({"before": old, "after": new}))


if __name__ == "__main__":
    main()
