"""Benchmark: bat_modal at a new impact location, its eigen-solve and its Python set-up apart.

Fig 8's bats (the ring and beam-only barrels and the rigid limits included) at fig 8's
locations, each call a miss of bat_modal's cache (a location not seen before). The time
inside bandeig's eigen-solvers (band_eigenpairs, lowest_eigenpairs: the outermost call)
is the solve; the rest of the call is the set-up (mesh, element matrices, bands, shell or
hoop), which issue 14 halves. Per location the fastest of a few fresh calls (each a
location 0.1 um away), then the median over locations and bats; old and new side by
side (bench/baseline.py). Run: make bench, or BATRIG_BASELINE_REF=<ref> to compare with
another main.
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from baseline import ratio_line, side_by_side  # noqa: E402

REPEATS = 5  # fresh calls per location: the fastest is the one the host did not disturb
BATS = ("ash", "reinforced", "aluminum", "aluminum-tapered")


def _timed_solvers(bandeig, batmodal, inside: list[float]) -> None:  # noqa: ANN001
    """Wrap the eigen-solvers both modules hold so that `inside` adds the outermost's time."""
    depth = [0]

    def wrap(f):  # noqa: ANN001, ANN202
        def timed(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
            depth[0] += 1
            t0 = time.perf_counter()
            try:
                return f(*args, **kwargs)
            finally:
                depth[0] -= 1
                if depth[0] == 0:
                    inside[0] += time.perf_counter() - t0
        return timed

    for name in ("band_eigenpairs", "lowest_eigenpairs"):
        for module in (bandeig, batmodal):
            if hasattr(module, name):
                setattr(module, name, wrap(getattr(module, name)))


def measure() -> dict:
    """Median per-location total and set-up (s) of bat_modal's miss path over fig 8."""
    from machine.studies.settings import StudySettings
    from solver import bandeig, batmodal
    from solver.bat import load_bat

    inside = [0.0]
    _timed_solvers(bandeig, batmodal, inside)
    locations = [x / 1e3 for x in StudySettings().locations_mm]
    bats = [load_bat(n) for n in BATS]
    bats += [dataclasses.replace(b, barrel_model=m) for b in bats if b.hollow
             for m in ("ring", "none")]
    bats += [load_bat(n).with_stiffness_scale(100.0) for n in ("ash", "aluminum")]
    totals, setups = [], []
    for bat in bats:
        batmodal.bat_modal(bat, 0.7123)  # kernels loaded, the bat's caches made
        for loc in locations:
            best_total = best_setup = float("inf")
            for r in range(REPEATS):
                batmodal._bat_modal.cache_clear()
                inside[0] = 0.0
                t0 = time.perf_counter()
                batmodal.bat_modal(bat, loc + 1e-7 * r)
                total = time.perf_counter() - t0
                best_total = min(best_total, total)
                best_setup = min(best_setup, total - inside[0])
            totals.append(best_total)
            setups.append(best_setup)
    return {"total_s": statistics.median(totals), "setup_s": statistics.median(setups)}


def main() -> None:
    """Print the old and new per-location figures and their ratios."""
    old, new = side_by_side(__file__, measure)
    print("bench_modal_setup: bat_modal at a new location, fig 8's bats and locations "
          "(median per location)")
    print(ratio_line("set-up (outside the eigen-solve)", old["setup_s"], new["setup_s"], 2.0))
    print(ratio_line("whole call", old["total_s"], new["total_s"]))


if __name__ == "__main__":
    main()
