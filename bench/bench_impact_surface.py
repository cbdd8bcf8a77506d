"""Benchmark: the impact surface that keeps the FE solver out of the real-time step.

Prints (1) the build time of one surface (ash x traditional x coarse, 2 workers, into a
fresh folder); (2) the cost of the contact step with the surface: resolve_hit on many
synthetic contacts (surface lookup, force resampled onto the plant's grid, reaction
torque and the hit ball's flight into the plant) as median, p99 and max, with its parts,
and the whole 1 ms machine step at the contacts of a short lockstep session; (3) the
worst errors against a direct bat_impact on random contacts, for every catalogue bat
(each surface built fresh: this part takes minutes).
Run: make bench (or .venv/bin/python bench/bench_impact_surface.py [CONTACTS]
[--no-accuracy]).
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from machine.config.machine import load_machine
from machine.plant.flight import fly
from machine.plant.impact import Contact, resolve_hit
from machine.plant.impactprovider import DirectImpact, SurfaceImpact
from machine.plant.impactsurface import load_surface
from machine.plant.plant import Flight
from machine.plant.surfacecheck import compare, direct_results, random_contacts
from machine.rig.rig import Rig
from machine.session.calibrate import calibrate, plc_config
from machine.session.protocols import sweep
from machine.session.session import Session
from solver.ball import load_ball
from solver.bat import load_bat

BATS = sorted(p.stem for p in (Path(__file__).parents[1] / "solver" / "data" / "bats")
              .glob("*.toml"))


def figures(times_s: list[float]) -> str:
    """median, p99 and max of times, in ms."""
    a = np.array(times_s) * 1e3
    return (f"median {np.median(a):.3f} ms, p99 {np.percentile(a, 99):.3f} ms, "
            f"max {a.max():.3f} ms ({a.size})")


class Clock:
    """Wall and this thread's CPU time of a block: on a shared machine the wall time's
    tail is other processes' (a busy loop of the same length shows the same p99)."""

    def __init__(self) -> None:
        self.wall: list[float] = []
        self.cpu: list[float] = []

    def __enter__(self) -> Clock:
        self._w, self._c = time.perf_counter(), time.thread_time()
        return self

    def __exit__(self, *exc: object) -> None:
        self.wall.append(time.perf_counter() - self._w)
        self.cpu.append(time.thread_time() - self._c)

    def lines(self, name: str) -> list[str]:
        """The block's figures, wall then CPU."""
        return [f"  {name:24s} wall {figures(self.wall)}",
                f"  {'':24s} CPU  {figures(self.cpu)}"]


def busy_loop() -> Clock:
    """A pure-Python loop of ~0.1 ms, 2000 times: what the machine's load adds to a block."""
    clock = Clock()
    for _ in range(2000):
        with clock:
            sum(range(1500))
    return clock


def contact_step(surface_impact: SurfaceImpact, n: int, seed: int) -> None:
    """resolve_hit with the surface on n synthetic contacts, and its parts."""
    machine = load_machine("default")
    bat = surface_impact.surface.spec.bat
    ball = surface_impact.surface.spec.ball
    plant = Rig(machine, bat, seed).plant
    rng = np.random.default_rng(seed)
    flight_cfg = machine.flight
    whole, lookup, feed = Clock(), Clock(), Clock()
    for i in range(n + 20):  # the first 20 warm up (numba, caches)
        loc = float(rng.uniform(0.40, 0.82))
        pitch = float(rng.uniform(26.0, 60.0))
        swing = float(rng.uniform(0.0, 35.0))
        omega = swing * (1.0 / plant.swing_radius_m)
        aim = loc - bat.pivot_m
        t0 = i * 10_000_000
        traj = fly(t0, np.array([aim, 1.2, 0.0]), np.array([0.0, -pitch, 0.0]),
                   flight_cfg.drag_k, flight_cfg.step_s)
        flight = Flight(traj, "pitch")
        plant.flights = [flight]
        t_c = t0 + 1_000_000
        state = traj.at(t_c)
        contact = Contact(t_c, 0.0, loc, omega, state[3:6], np.array([0.0, 1.0, 0.0]), flight)
        warm = i < 20
        with Clock() if warm else whole:
            hit = resolve_hit(plant, contact, ball, "coarse", surface_impact)
        if warm:
            continue
        # the parts, again on the same contact (the plant takes a second hit ball)
        flight.until_ns = math.inf
        with lookup:
            r = surface_impact.solve(bat, loc, hit.swing_speed_m_s, hit.pitch_speed_m_s)
        with feed:
            plant.apply_impact(t_c, plant.dt_ns, -r.force_N[:100], hit.hit_velocity)
    for line in (*whole.lines("resolve_hit (surface)"), *lookup.lines("  surface lookup"),
                 *feed.lines("  plant.apply_impact"), *busy_loop().lines("(busy loop ~0.1 ms)")):
        print(line)
    print(f"  fallbacks to the solver: {surface_impact.fallbacks}")


def session_steps(surface_impact: SurfaceImpact, shots: int) -> None:
    """The whole 1 ms machine step at each contact of a lockstep session with the surface."""
    machine = load_machine("default")
    bat, ball = surface_impact.surface.spec.bat, surface_impact.surface.spec.ball
    cfg = plc_config(calibrate(machine, bat), machine, bat)
    with Session(machine, bat, ball, cfg, seed=1, impact=surface_impact) as s:
        step = s.machine_step
        at_contact, others = Clock(), Clock()
        advance = step.advance

        def timed(t_ns: int):
            clock = Clock()
            with clock:
                hit = advance(t_ns)
            into = at_contact if hit is not None else others
            into.wall += clock.wall
            into.cpu += clock.cpu
            return hit

        step.advance = timed  # type: ignore[method-assign]
        locs = list(np.linspace(550.0, 800.0, shots))
        sweep(s, locs, 1, 22.0, 27.0, lambda o: None)
    for line in (*at_contact.lines("machine step at contact"),
                 *others.lines("machine step otherwise")):
        print(line)
    print(f"  fallbacks to the solver: {surface_impact.fallbacks}")


def main() -> None:
    """Print the surface benchmark's figures."""
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    n = int(args[0]) if args else 500
    ball = load_ball("traditional")
    with tempfile.TemporaryDirectory() as tmp:
        bat = load_bat("ash")
        w0 = time.perf_counter()
        surface = load_surface(bat, ball, "coarse", tmp, workers=2)
        build_s = time.perf_counter() - w0
        print(f"bench_impact_surface: build ash x traditional x coarse on 2 workers: "
              f"{build_s:.1f} s ({surface.spec.grid.size} solves: "
              f"{len(surface.spec.grid.locations_m)} locations x "
              f"{len(surface.spec.grid.speeds_m_s)} approach speeds)")
        provider = SurfaceImpact(surface, DirectImpact(ball, "coarse"))
        contact_step(provider, n, seed=3)
        session_steps(provider, 6)
        if "--no-accuracy" in sys.argv:
            return
        print("accuracy against bat_impact, 60 random contacts per bat "
              "(swing 0-35, pitch 26-60 m/s, the whole grid's locations):")
        for name in BATS:
            b = load_bat(name)
            w0 = time.perf_counter()
            s = load_surface(b, ball, "coarse", Path(tmp) / name, workers=2)
            built = time.perf_counter() - w0
            contacts = random_contacts(s, 60, seed=11)
            worst = compare(s, contacts, direct_results(s, contacts, workers=2))
            print(f"  {name} (built in {built:.0f} s):")
            for line in worst.lines():
                print(f"    {line}")


if __name__ == "__main__":
    main()
