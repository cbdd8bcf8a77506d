"""The impacts the solver's speed work must not move: run them, or write them from the old main.

    python tools/impact_golden.py --write   # the cases on the main before issue 14's speed
                                            # work, into tests/golden/impacts_before_speedup.json
    python tools/impact_golden.py --write --ref REF --reason TEXT  # ... on another commit:
                                            # a deliberate change of results, recorded
    python tools/impact_golden.py --check   # the cases on today's code: the worst changes
    python tools/impact_golden.py --sensitivity  # today's code against itself with the
                                            # ball's speed moved by 1 ulp either way

The cases: both catalogue bats and the sleeved (reinforced) bat at five locations from 450
to 850 mm, on the coarse ball mesh at two swing/pitch speeds, a few on the default mesh, and
the ball on the rigid wall. `--write` runs this script a second time in a child process
against a git worktree of the old main (bench/baseline.py, as the benches do), so the file
holds what the code before the change computed; tests/test_solver_speed_regression.py
compares today's code with it.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parent.parent
GOLDEN = REPO / "tests" / "golden" / "impacts_before_speedup.json"
QUANTITIES = ("hit_speed_m_s", "omega_after_rad_s", "impulse_N_s", "peak_force_N",
              "pivot_reaction_max_N", "peak_bending_stress_Pa", "steps")

BATS = ("ash", "aluminum", "reinforced")
LOCATIONS_MM = (450.0, 550.0, 650.0, 750.0, 850.0)
SPEEDS = ((22.0, 27.0), (30.0, 40.0))  # (swing, pitch) m/s: the demo's and a hard BBCOR-like hit
DEFAULT_MESH = (("ash", 700.0), ("aluminum", 700.0), ("aluminum", 500.0))
# The file holds impacts at the step it was written at, the contact springs sized on the
# same step, both named here so that a change of the defaults (a discretisation, guarded by
# tests/test_solver_step.py) leaves this file guarding the arithmetic.
WRITTEN_TSSFAC = 0.85


def cases() -> list[dict[str, Any]]:
    """Every guarded impact as its inputs (bat, location mm, speeds m/s, mesh) or a wall hit."""
    out: list[dict[str, Any]] = []
    for bat in BATS:
        for loc in LOCATIONS_MM:
            for swing, pitch in SPEEDS:
                out.append({"kind": "bat", "bat": bat, "location_mm": loc, "swing": swing,
                            "pitch": pitch, "mesh": "coarse"})
    for bat, loc in DEFAULT_MESH:
        out.append({"kind": "bat", "bat": bat, "location_mm": loc, "swing": 22.0,
                    "pitch": 27.0, "mesh": "default"})
    out.append({"kind": "wall", "speed": 30.0, "mesh": "coarse"})
    out.append({"kind": "wall", "speed": 30.0, "mesh": "default"})
    return out


def written_step() -> Any:
    """The FE options at the step the file was written at (tssfac 0.85 of the element
    estimate, the contact springs sized on it), on the code before or after the springs got
    a step of their own (penalty_tssfac)."""
    import dataclasses

    from solver.ballfe import FEOptions

    if "penalty_tssfac" in {f.name for f in dataclasses.fields(FEOptions)}:
        return FEOptions(tssfac=WRITTEN_TSSFAC, penalty_tssfac=WRITTEN_TSSFAC)
    return FEOptions(tssfac=WRITTEN_TSSFAC)


def run_case(case: dict[str, Any], ulps: int = 0) -> dict[str, float]:
    """The guarded quantities of one case (SI units; the wall's hit speed is its rebound)
    at the file's step; ulps moves the ball's speed (the pitch, or the wall) that many ulp."""
    from solver.ball import load_ball

    ball = load_ball("traditional")
    options = written_step()
    if case["kind"] == "wall":
        from solver.wall import wall_impact

        w = wall_impact(ball, _nudged(case["speed"], ulps), mesh=case["mesh"], options=options)
        return {"hit_speed_m_s": w.rebound_m_s, "omega_after_rad_s": 0.0,
                "impulse_N_s": float(np.trapezoid(w.force_N, w.t_s)),
                "peak_force_N": w.peak_force_N, "pivot_reaction_max_N": 0.0,
                "peak_bending_stress_Pa": 0.0, "steps": float(w.impact.steps)}
    from solver.bat import load_bat
    from solver.batimpact import bat_impact

    bat = load_bat(case["bat"])
    if bat.hollow and hasattr(bat, "barrel_model"):
        # The golden file predates the shell barrel: it guards the solver with the ring.
        import dataclasses

        bat = dataclasses.replace(bat, barrel_model="ring")
    r = bat_impact(bat, ball, case["location_mm"] * 1e-3, case["swing"],
                   _nudged(case["pitch"], ulps), mesh=case["mesh"], options=options)
    return {"hit_speed_m_s": r.hit_speed_m_s, "omega_after_rad_s": r.omega_after_rad_s,
            "impulse_N_s": float(np.trapezoid(r.force_N, r.t_s)),
            "peak_force_N": r.peak_force_N, "pivot_reaction_max_N": r.pivot_reaction_max_N,
            "peak_bending_stress_Pa": r.peak_bending_stress_Pa, "steps": float(r.steps)}


def _nudged(value: float, ulps: int) -> float:
    """value moved by ulps units in the last place (toward +inf for ulps > 0)."""
    for _ in range(abs(ulps)):
        value = float(np.nextafter(value, np.inf if ulps > 0 else -np.inf))
    return value


@contextlib.contextmanager
def nudged_mesh(seed: int) -> Iterator[None]:
    """Within: every ball mesh's nonzero node coordinates moved by 1 ulp, up or down at
    random (seeded): the same mesh to round-off, with other round-off in every element."""
    import solver.ballfe as ballfe

    original = ballfe.ball_mesh

    def nudged(radius_m: float, level: str = "default") -> Any:
        grid = original(radius_m, level)
        rng = np.random.default_rng(seed)
        x = np.array(grid.nodes)
        away = np.where(rng.random(x.shape) < 0.5, -np.inf, np.inf)
        x = np.where(x != 0.0, np.nextafter(x, away), x)
        return dataclasses.replace(grid, nodes=x)

    ballfe.ball_mesh = nudged
    try:
        yield
    finally:
        ballfe.ball_mesh = original


def relative_change(old: float, new: float) -> float:
    """|new - old| / |old| (0 when both are 0)."""
    if old == new:
        return 0.0
    return abs(new - old) / abs(old) if old != 0.0 else float("inf")


def run_all() -> list[dict[str, Any]]:
    """Every case with its results, in order."""
    return [{"case": c, "result": run_case(c)} for c in cases()]


def write_from_baseline(ref: str | None = None, reason: str | None = None) -> None:
    """Run the cases against a git ref (a child process; the old main unless given) and
    write the golden file, its history carried over with this write and its reason."""
    sys.path.insert(0, str(REPO / "bench"))
    from baseline import BASELINE_REF, baseline_tree, run_child

    ref = ref or BASELINE_REF
    if ref != BASELINE_REF and not reason:
        raise SystemExit("impact_golden: --ref other than the old main needs --reason TEXT")
    rows = run_child(__file__, ["--child"], baseline_tree(ref))["rows"]
    first = {"ref": BASELINE_REF, "reason": "the main before issue 14's speed work"}
    history = json.loads(GOLDEN.read_text()).get("history", [first]) if GOLDEN.exists() else []
    if ref != BASELINE_REF:
        history.append({"ref": ref, "reason": reason})
    elif not history:
        history.append(first)
    GOLDEN.write_text(json.dumps({
        "about": f"bat and wall impacts computed by {ref}, the reference issue 14's speed "
                 "work is held to; written by tools/impact_golden.py --write (history: "
                 "why each write moved it)",
        "baseline_ref": ref, "history": history, "rows": rows}, indent=1) + "\n")
    print(f"wrote {len(rows)} cases from {ref} to {GOLDEN.relative_to(REPO)}")


def check() -> None:
    """Run the cases on today's code and print the worst relative change per quantity."""
    rows = json.loads(GOLDEN.read_text())["rows"]
    worst = dict.fromkeys(QUANTITIES, (0.0, None))
    changes: dict[str, list[float]] = {q: [] for q in QUANTITIES}
    for row in rows:
        new = run_case(row["case"])
        for q in QUANTITIES:
            rel = relative_change(row["result"][q], new[q])
            changes[q].append(rel)
            if rel >= worst[q][0]:
                worst[q] = (rel, row["case"])
    moved = sum(c > 0.0 for c in changes["steps"])
    print(f"{len(rows)} cases, {moved} with another number of steps")
    for q, (rel, case) in worst.items():
        print(f"  {q:24s} median {np.median(changes[q]):.2e}  worst {rel:.3e}  {case}")


def sensitivity() -> None:
    """Today's code against itself with inputs 1 ulp apart: the spread that round-off
    alone gives each quantity (worst and median relative change over the cases, and how
    many runs changed their number of steps). Two kinds: the ball's speed +-1 ulp (every
    node alike), and every node coordinate +-1 ulp at random (three seeds)."""
    base = [run_case(c) for c in cases()]
    kinds = {"ball speed +-1 ulp": [(u, None) for u in (1, -1)],
             "node coordinates +-1 ulp": [(0, seed) for seed in (1, 2, 3)]}
    for kind, runs in kinds.items():
        changes: dict[str, list[float]] = {q: [] for q in QUANTITIES}
        worst = dict.fromkeys(QUANTITIES, (0.0, None))
        moved_steps = 0
        for ulps, seed in runs:
            with nudged_mesh(seed) if seed is not None else contextlib.nullcontext():
                for case, old in zip(cases(), base, strict=True):
                    new = run_case(case, ulps)
                    moved_steps += new["steps"] != old["steps"]
                    for q in QUANTITIES:
                        rel = relative_change(old[q], new[q])
                        changes[q].append(rel)
                        if rel >= worst[q][0]:
                            worst[q] = (rel, case)
        print(f"{kind}, {len(runs)} x {len(base)} runs: {moved_steps} changed their number "
              "of steps")
        for q, (rel, case) in worst.items():
            print(f"  {q:24s} median {np.median(changes[q]):.2e}  worst {rel:.3e}  {case}")


def main() -> None:
    """Command line: --write (from the old main), --check (today's code), --sensitivity
    (today's code, 1 ulp apart), --child (internal)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--ref", help="with --write: the git ref to compute the cases on")
    ap.add_argument("--reason", help="with --write --ref: why the reference moves")
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--sensitivity", action="store_true")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--baseline-child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps({"rows": run_all()}))
    elif args.write:
        write_from_baseline(args.ref, args.reason)
    elif args.check:
        check()
    elif args.sensitivity:
        sensitivity()
    else:
        ap.error("use --write or --check")


if __name__ == "__main__":
    main()
