"""Run a benchmark's measurement against the main before a change, side by side with today's.

A speed target is a ratio, and machines differ by more than the targets, so the old code
and the new are measured in one bench run on one machine. The old main is checked out in
a git worktree (`.bench-baseline/<ref>`, kept between runs) and the same bench script
runs a second time in a child process with that tree first on `sys.path`: the bench's
code is today's, the `solver`, `plc` and `machine` it imports are the old ones. A bench
therefore measures through calls both versions have.

    from baseline import side_by_side
    old, new = side_by_side(__file__, measure, ["--json-args"])

On a shared or virtual machine the speed of the host drifts within a run (the same kernel
here took 11.5 us in one run and 21.5 in the next), and the old code's turn and the new
one's fall at different moments. BATRIG_BENCH_PAIRS=N (default 1) runs both N times,
alternately, each in a fresh child process (a second run in one process would find its
caches warm), and gives each figure's median over the N runs: the drift then falls on
both alike.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

# main before issue 14's speed work: the figures the issue quotes were measured on it.
BASELINE_REF = "63519e9"
REPO = Path(__file__).resolve().parent.parent
CHILD_FLAG = "--baseline-child"


def baseline_tree(ref: str | None = None) -> Path:
    """The worktree of the baseline ref (created on first use), from env BATRIG_BASELINE_REF
    or BASELINE_REF."""
    ref = ref or os.environ.get("BATRIG_BASELINE_REF", BASELINE_REF)
    tree = REPO / ".bench-baseline" / ref
    if not (tree / "solver").is_dir():
        tree.parent.mkdir(exist_ok=True)
        subprocess.run(["git", "-C", str(REPO), "worktree", "prune"], check=True)
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "--force",
                        str(tree), ref], check=True, capture_output=True)
    return tree


def is_child() -> bool:
    """True inside the baseline's child process."""
    return CHILD_FLAG in sys.argv


def child_env(tree: Path) -> dict[str, str]:
    """The environment that makes `tree`'s packages shadow the editable install."""
    path = os.environ.get("PYTHONPATH")
    return dict(os.environ, PYTHONPATH=str(tree) + (os.pathsep + path if path else ""))


def run_child(script: str, args: list[str], tree: Path) -> dict:
    """Run `script args` against `tree`'s code; its last stdout line is the JSON result."""
    out = subprocess.run([sys.executable, script, *args, CHILD_FLAG], env=child_env(tree),
                         check=True, capture_output=True, text=True, cwd=REPO).stdout
    return json.loads(out.strip().splitlines()[-1])


def report_child(result: dict) -> None:
    """Print the child's result as the one JSON line its parent reads."""
    print(json.dumps(result))


def side_by_side(script: str, measure: Callable[[], dict], args: list[str] | None = None,
                 ref: str | None = None) -> tuple[dict, dict]:
    """(baseline result, today's result) of `measure`: the baseline's in a child process
    against the old tree, today's in this one; with BATRIG_BENCH_PAIRS=N > 1, both N times
    in alternate child processes, and each figure their median. In a child, report and
    exit."""
    if is_child():
        report_child(measure())
        raise SystemExit(0)
    pairs = bench_pairs()
    old_tree = baseline_tree(ref)
    if pairs == 1:
        return run_child(script, list(args or []), old_tree), measure()
    olds, news = [], []
    for _ in range(pairs):
        olds.append(run_child(script, list(args or []), old_tree))
        news.append(run_child(script, list(args or []), REPO))
    return median_result(olds), median_result(news)


def bench_pairs() -> int:
    """BATRIG_BENCH_PAIRS: how many alternate runs of the old and the new code (>= 1)."""
    raw = os.environ.get("BATRIG_BENCH_PAIRS", "1")
    if not raw.isdigit() or int(raw) < 1:
        print(f"BATRIG_BENCH_PAIRS={raw!r} is not allowed: use a whole number >= 1",
              file=sys.stderr)
        raise SystemExit(2)
    return int(raw)


def median_result(results: list[dict]) -> dict:
    """One result of several runs' alike results: the median of each number (bools and
    strings, and lists, from the first run)."""
    first = results[0]
    out = {}
    for key, value in first.items():
        values = [r[key] for r in results]
        if isinstance(value, dict):
            out[key] = median_result(values)
        elif isinstance(value, int | float) and not isinstance(value, bool):
            out[key] = statistics.median(values)
        else:
            out[key] = value
    return out


def process_seconds(cmd: list[str], repeats: int, env: dict[str, str] | None = None,
                    cwd: str | Path | None = None) -> float:
    """Median wall time (s) of `cmd` as a fresh process over `repeats` runs, after one
    untimed run (the OS's file cache, numba's cache)."""
    subprocess.run(cmd, check=True, capture_output=True, env=env, cwd=cwd)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env=env, cwd=cwd)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def ratio_line(name: str, old_s: float, new_s: float, target: float | None = None) -> str:
    """One line: old and new times (s) and the speed-up, against a target if given."""
    ratio = old_s / new_s if new_s > 0 else float("inf")
    goal = f" (target {target:g}x: {'met' if ratio >= target else 'NOT met'})" if target else ""
    return (f"  {name:38s} before {_fmt(old_s)}  after {_fmt(new_s)}  "
            f"speed-up {ratio:5.2f}x{goal}")


def _fmt(seconds: float) -> str:
    return f"{seconds * 1e3:9.2f} ms" if seconds < 1.0 else f"{seconds:9.2f} s "
