"""Benchmark: one ball-on-bat impact, the main before issue 14's speed work and today's.

Per bat (ash, aluminum) and ball mesh, the median wall time of a whole `bat_impact` at
700 mm, 22 m/s swing, 27 m/s pitch (modal model, FE run, bat response) after compilation,
repeated at that location as a session's shots are; then the median over a sweep in which
every call is at a new location (450-850 mm, so no modal model is reused); then the wall
time of a fresh `batrig impact` process (numba cache warm). The old main runs in a child
process against a git worktree of it (bench/baseline.py). Last, the flops of one element
update, counted from the kernel's source, the rate achieved and this core's peak.
Single-threaded (BLAS held to one thread). Run: make bench (or .venv/bin/python
bench/bench_impact.py).
"""

from __future__ import annotations

import ast
import inspect
import os
import re
import statistics
import sys
import textwrap
import time
from pathlib import Path

# One thread, as issue 14's figures are: OpenBLAS's worker threads otherwise spin a second
# core after each small matrix product (the bat response's), doubling the CPU time for no
# gain in wall time. Set before numpy loads; the old main's child process inherits it.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline import (  # noqa: E402
    baseline_tree,
    child_env,
    process_seconds,
    ratio_line,
    side_by_side,
)

from solver.ball import load_ball  # noqa: E402
from solver.bat import load_bat  # noqa: E402
from solver.batimpact import bat_impact  # noqa: E402

BATS = ("ash", "aluminum")
MESHES = ("coarse", "default", "fine")
REPEATS = {"coarse": 15, "default": 15, "fine": 5}
SWEEP = 9  # impacts at distinct locations per bat (default mesh)
CLI_RUNS = 5
CLI_ARGS = ["impact", "--bat", "ash", "--ball", "traditional", "--location", "700",
            "--swing-speed", "22", "--pitch-speed", "27", "--json"]


def median_time(fn, repeats: int) -> tuple[float, float]:  # noqa: ANN001
    """Median (wall, process CPU) time (s) of fn() over repeats calls.

    CPU time is the steadier figure on a shared machine (time spent waiting for a core
    is not in it); BLAS threads add theirs, so the eigen-solver counts double there.
    """
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu)


def measure() -> dict:
    """Median seconds per (bat, mesh) at one location and over a sweep; elements x steps."""
    ball = load_ball("traditional")
    out: dict = {}
    for name in BATS:
        bat = load_bat(name)
        for mesh in MESHES:
            r = bat_impact(bat, ball, 0.70, 22.0, 27.0, mesh=mesh)  # compile / warm up
            wall, cpu = median_time(
                lambda b=bat, m=mesh: bat_impact(b, ball, 0.70, 22.0, 27.0, mesh=m), REPEATS[mesh])
            out[f"{name}/{mesh}"] = {"s": wall, "cpu": cpu, "elements": r.n_elements,
                                     "steps": r.steps, "hit": r.hit_speed_m_s}
        # Off the 700 mm above, so that every call builds its modal model.
        locations = iter(np.linspace(0.455, 0.845, SWEEP))
        wall, cpu = median_time(
            lambda b=bat, at=locations: bat_impact(b, ball, float(next(at)), 22.0, 27.0), SWEEP)
        out[f"{name}/sweep"] = {"s": wall, "cpu": cpu}
    return out


def cli_seconds(env: dict[str, str]) -> float:
    """Median wall time (s) of a fresh `batrig impact` process, numba cache warmed first."""
    cmd = [sys.executable, "-c", "from machine.cli.main import main; main()", *CLI_ARGS]
    return process_seconds(cmd, CLI_RUNS, env=dict(env, NUMBA_NUM_THREADS="1"))


def _constant(node: ast.AST) -> bool:
    """True for arithmetic on literals and module constants (UPPER_CASE names) alone, which
    the compiler folds (1.0 / 3.0, 1.0 / LOG_RANGE): no flop at run time."""
    if isinstance(node, ast.Constant):
        return True
    if isinstance(node, ast.Name):
        return node.id.isupper()
    if isinstance(node, ast.UnaryOp):
        return _constant(node.operand)
    if isinstance(node, ast.BinOp):
        return _constant(node.left) and _constant(node.right)
    return False


def _flops(fn, helpers: dict[str, int] | None = None, loop_var: str | None = None) -> int:  # noqa: ANN001
    """Arithmetic in fn: + - * / and sqrt as 1 each, helpers at their count.

    With loop_var, only in fn's `for loop_var in ...` loops (the element loop's passes over
    a chunk, `for j`, and not the gather's index loops), else in the whole body. Index
    arithmetic (inside subscripts), arithmetic the compiler folds (on constants alone) and
    comparisons are not counted; both arms of a conditional expression are (the vector code
    computes both and selects).
    """
    tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    bodies = [tree] if loop_var is None else [
        n for n in ast.walk(tree) if isinstance(n, ast.For)
        and isinstance(n.target, ast.Name) and n.target.id == loop_var]
    count = 0
    for body in bodies:
        in_index = {id(n) for s in ast.walk(body) if isinstance(s, ast.Subscript)
                    for n in ast.walk(s.slice)}
        for node in ast.walk(body):
            if id(node) in in_index or _constant(node):
                continue
            if isinstance(node, ast.BinOp | ast.AugAssign) and isinstance(
                    node.op, ast.Add | ast.Sub | ast.Mult | ast.Div):
                count += 1
            elif isinstance(node, ast.Call):
                name = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(
                    node.func, "id", "")
                count += 1 if name == "sqrt" else (helpers or {}).get(name, 0)
    return count


def element_flops() -> int:
    """Flops of one element update (solver.ballfe_element.element_update's element loop)."""
    from solver import ballfe_element as el
    from solver import viscoelastic as ve

    # log_and_iso and the Maxwell helpers are inlined: count their straight-line bodies.
    helpers = {f.__name__: _flops(f.py_func) for f in (
        el.log_and_iso, ve.maxwell_update, ve.maxwell_dissipation_rate)}
    return _flops(el.element_update.py_func, helpers, loop_var="j")


def element_update_seconds() -> tuple[float, int]:
    """Median CPU time (s) of one element_update call on the default ball mesh, and its
    number of elements (today's code only: its signature is not the old main's)."""
    from solver import ballfe_element as el
    from solver import ballfe_setup as setup
    from solver.ballfe import FEOptions

    grid, par, x, ref = setup.mesh_at_rest(load_ball("traditional"), "default", FEOptions())
    ne = grid.n_elements
    state = el.chunked(np.hstack(setup.fresh_state(ne)))
    # The loop is branch-free (both arms of every select are computed), so any sound state
    # costs the same: the mesh at rest, nodes moving at random (some elements squeezed).
    v = 0.1 * np.random.default_rng(1).standard_normal(x.shape)
    conn = el.chunked_conn(grid.elements)
    args = (np.ascontiguousarray(x[:, 0]), np.ascontiguousarray(x[:, 1]),
            np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1]), 1e-7,
            conn, el.corner_runs(conn), el.chunked(ref), state, par,
            np.empty(el.N_GEO * el.CHUNK), np.zeros((el.n_chunks(ne), el.N_OUT * el.CHUNK)), ne)
    el.element_update(*args)
    times = []
    for _ in range(40):
        c0 = time.process_time()
        for _ in range(100):
            el.element_update(*args)
        times.append((time.process_time() - c0) / 100)
    return statistics.median(times), ne


def core_peak() -> tuple[float, str]:
    """Double-precision peak (flop/s) of one core and how it was derived, from /proc/cpuinfo."""
    text = Path("/proc/cpuinfo").read_text()
    mhz = float(re.search(r"cpu MHz\s*:\s*([\d.]+)", text).group(1))
    flags = set(re.search(r"flags\s*:\s*(.*)", text).group(1).split())
    lanes = 8 if "avx512f" in flags else 4 if "avx2" in flags else 2
    fma = 2 if "fma" in flags else 1  # flops per lane per unit-op: 2 with FMA
    units = 2  # FMA pipes per core (Zen 2/3 and Intel cores since Haswell have two)
    peak = mhz * 1e6 * units * fma * lanes
    return peak, (f"{mhz:.0f} MHz x {units} FMA units x {fma} (FMA) x {lanes} lanes "
                  f"({'avx512f' if lanes == 8 else 'avx2' if lanes == 4 else 'sse2'}"
                  f"{', fma' if fma == 2 else ''})")


def main() -> None:
    """Print the impact benchmark's figures, before and after."""
    old, new = side_by_side(__file__, measure)
    load = os.getloadavg()[0]
    print(f"bench_impact: bat_impact, traditional ball, 22 m/s swing, 27 m/s pitch, one thread"
          f" (load average {load:.1f} on {os.cpu_count()} cores)")
    for name in BATS:
        for mesh in MESHES:
            key = f"{name}/{mesh}"
            print(ratio_line(f"{name:8s} {mesh:7s} at 700 mm", old[key]["s"], new[key]["s"],
                             6.0 if mesh == "default" else None))
            print(ratio_line("    the same, CPU time", old[key]["cpu"], new[key]["cpu"]))
            rel = abs(new[key]["hit"] / old[key]["hit"] - 1.0)
            print(f"  {'':38s} {new[key]['elements']} elements x {new[key]['steps']} steps,"
                  f" hit {new[key]['hit']:.9f} m/s (change {rel:.1e})")
        sweep = f"{name}/sweep"
        print(ratio_line(f"{name:8s} default sweep, new location", old[sweep]["s"],
                         new[sweep]["s"]))
        print(ratio_line("    the same, CPU time", old[sweep]["cpu"], new[sweep]["cpu"]))
    print(ratio_line("fresh `batrig impact` process", cli_seconds(child_env(baseline_tree())),
                     cli_seconds(dict(os.environ))))
    flops = element_flops()
    peak, how = core_peak()
    key = "ash/default"
    rate = flops * new[key]["elements"] * new[key]["steps"] / new[key]["cpu"]
    print(f"  one element update: {flops} flops (+ - * / sqrt counted 1 each in the element "
          "loop's source, log_and_iso and the Maxwell helpers inlined, constants folded; an FMA"
          " is 2)")
    print(f"  {key}: {rate / 1e9:.2f} Gflop/s over the whole impact (CPU time),"
          f" {100 * rate / peak:.1f} % of"
          f" this core's double-precision peak {peak / 1e9:.1f} Gflop/s = {how}")
    call, ne = element_update_seconds()
    alone = flops * ne / call
    print(f"  element_update alone: {call * 1e6:.2f} us per call of {ne} elements"
          f" ({call / ne * 1e9:.1f} ns each, its node gather included), {alone / 1e9:.2f}"
          f" Gflop/s, {100 * alone / peak:.1f} % of that peak")


if __name__ == "__main__":
    main()
