"""The impact surface: why two axes suffice, how close it stays to the solver, its cache."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from machine.plant.impactprovider import SurfaceImpact, impact_solver
from machine.plant.impactsurface import SurfaceSpec, read_surface, surface_grid
from machine.plant.surfacecheck import compare, direct_results, impulse_N_s, random_contacts
from solver.ball import load_ball
from solver.bat import load_bat
from solver.batimpact import bat_impact
from solver.batmodal import swing_omega
from solver.errors import ModelError

FRAME_FREE = ("ball_internal_J", "bat_vibration_J", "dissipated_viscoelastic_J", "residual_J")


@pytest.mark.parametrize(("location_m", "swing", "pitch"), [(0.70, 20.0, 30.0),
                                                            (0.85, 35.0, 60.0)])
def test_one_approach_speed_one_outcome(location_m: float, swing: float, pitch: float) -> None:
    # The bat is linear (modes about a pin) and the FE ball Galilean-invariant, so the
    # swinging bat and the bat at rest hit by a ball at v_rel = v_p + omega1 r are one
    # impact seen from two frames. They agree to round-off: the explicit solver works in
    # absolute positions and velocities, which differ between the frames (measured: u
    # and omega1 - omega2 to 6e-7, peak force, pivot reaction and stress to 1e-4, the
    # dissipation to 1e-5). Bulk viscosity and hourglass energy (< 1 % of the energy in)
    # are sums of round-off-sensitive terms and agree to 0.6 % only; they are not tested.
    bat, ball = load_bat("ash"), load_ball("traditional")
    omega1 = swing_omega(bat, swing)
    r = location_m - bat.pivot_m
    v_rel = pitch + omega1 * r
    a = bat_impact(bat, ball, location_m, swing, pitch, mesh="coarse")
    b = bat_impact(bat, ball, location_m, 0.0, v_rel, mesh="coarse")
    assert a.hit_speed_m_s + pitch == pytest.approx(b.hit_speed_m_s + v_rel, rel=1e-5)
    assert a.omega_before_rad_s - a.omega_after_rad_s == pytest.approx(
        b.omega_before_rad_s - b.omega_after_rad_s, rel=1e-5)
    for field in ("peak_force_N", "pivot_reaction_max_N", "peak_bending_stress_Pa",
                  "contact_time_s"):
        assert getattr(a, field) == pytest.approx(getattr(b, field), rel=1e-3), field
    for key in FRAME_FREE:
        # residual is a small difference of large terms: 1e-3 of the energy in, absolute
        assert a.energy[key] == pytest.approx(b.energy[key], rel=1e-3,
                                              abs=1e-3 * b.energy["kinetic_in_J"]), key
    # The frame's own energies follow from the speeds and the model's MOI (from the
    # rigid energy of the bat at rest after the hit: omega2 = -(omega1 - omega2)).
    moi = 2.0 * b.energy["bat_rigid_J"] / b.omega_after_rad_s**2
    m = ball.mass_kg
    assert a.energy["kinetic_in_J"] == pytest.approx(0.5 * m * pitch**2 + 0.5 * moi * omega1**2,
                                                     rel=1e-9)
    assert a.energy["ball_translation_J"] == pytest.approx(0.5 * m * a.hit_speed_m_s**2,
                                                           rel=1e-9)
    assert a.energy["bat_rigid_J"] == pytest.approx(0.5 * moi * a.omega_after_rad_s**2,
                                                    rel=1e-6)


def test_surface_holds_the_targets_on_random_contacts(surface_cache) -> None:
    # Targets of machine/plant/surfacecheck.py: each worst error is a fraction of its allowance.
    # The peak force meets its 1 % in the median only: the direct solver's own peak
    # scatters by 2-3 % between approach speeds 10 % apart (the penalty contact's ringing
    # on the coarse mesh, measured on ash at 700 and 855 mm), and an interpolated value
    # carries its nodes' scatter against the target's: up to twice 3 % at worst.
    _, surface = surface_cache
    contacts = random_contacts(surface, 40, seed=7)
    worst = compare(surface, contacts, direct_results(surface, contacts, workers=2))
    print("\n".join(worst.lines()))  # noqa: T201 - the figures, shown with pytest -s
    assert worst.hit[0] <= 1.0
    assert worst.impulse[0] <= 1.0
    assert worst.omega[0] <= 1.0
    assert worst.peak_median <= 0.01
    assert worst.peak[1] <= 0.06


def test_surface_result_is_a_whole_bat_impact(surface_cache) -> None:
    _, surface = surface_cache
    bat, ball = surface.spec.bat, surface.spec.ball
    a = surface.impact(0.70, 20.0, 30.0)
    d = bat_impact(bat, ball, 0.70, 20.0, 30.0, mesh="coarse")
    u = a.hit_speed_m_s + a.pitch_speed_m_s
    # The force history's impulse is m u by construction (the ball's momentum change).
    assert impulse_N_s(a) == pytest.approx(ball.mass_kg * u, rel=1e-12)
    # ... as the solver's is (its force is what changed the ball's momentum).
    assert impulse_N_s(d) == pytest.approx(ball.mass_kg * (d.hit_speed_m_s + 30.0), rel=1e-3)
    assert np.all(np.diff(a.t_s) > 0)
    assert a.t_s[-1] == pytest.approx(d.t_s[-1], abs=1e-5)  # both end 2 ms after contact
    # Eq 7 from the surface's own v_h and omegas, as bat_impact computes it.
    r = 0.70 - bat.pivot_m
    assert a.cor == pytest.approx((a.hit_speed_m_s - a.omega_after_rad_s * r)
                                  / (30.0 + a.omega_before_rad_s * r), rel=1e-12)
    assert a.omega_before_rad_s == d.omega_before_rad_s
    # The pivot reaction and the bending stress: 10 % (their maxima switch between
    # oscillation peaks from one grid node to the next; no target was set on them).
    assert a.pivot_reaction_max_N == pytest.approx(d.pivot_reaction_max_N, rel=0.1)
    assert a.peak_bending_stress_Pa == pytest.approx(d.peak_bending_stress_Pa, rel=0.1)
    assert a.peak_bending_stress_at_m == pytest.approx(d.peak_bending_stress_at_m, abs=0.05)
    assert set(a.energy) == set(d.energy)
    assert a.energy["bat_vibration_J"] == pytest.approx(d.energy["bat_vibration_J"], rel=0.02)
    assert a.steps == 0 and a.n_elements == d.n_elements


def test_outside_the_domain_falls_back_to_the_solver_and_counts(surface_cache) -> None:
    _, surface = surface_cache
    grid = surface.spec.grid
    top = grid.locations_m[-1]
    assert surface.impact(top + 0.5e-3, 0.0, 30.0) is None  # past the last node, on the bat
    assert surface.impact(0.7, 0.0, 0.5 * grid.speeds_m_s[0]) is None  # too slow
    assert surface.impact(0.7, 35.0, 1.1 * grid.speeds_m_s[-1]) is None  # too fast
    assert surface.impact(0.7, -1.0, 30.0) is None
    provider = SurfaceImpact(surface, impact_solver("direct", surface.spec.bat,
                                                    surface.spec.ball, "coarse"))
    bat = surface.spec.bat
    r = provider.solve(bat, top + 0.5e-3, 0.0, 30.0)
    assert provider.fallbacks == 1 and provider.answered == 0
    assert r.steps > 0  # the FE solver answered it
    provider.solve(bat, 0.7, 10.0, 30.0)
    assert provider.fallbacks == 1 and provider.answered == 1
    provider.solve(load_bat("aluminum"), 0.7, 10.0, 30.0)  # not the surface's bat
    assert provider.fallbacks == 2


def test_unknown_provider_is_one_clear_error() -> None:
    with pytest.raises(ModelError, match="'exact'.*direct, surface"):
        impact_solver("exact", load_bat("ash"), load_ball("traditional"), "coarse")


def test_a_second_process_loads_the_surface_from_the_cache(surface_cache) -> None:
    folder, surface = surface_cache
    exe = Path(sys.executable).with_name("batrig")
    out = subprocess.run([str(exe), "machine", "surface", "--bat", "ash", "--ball",
                          "traditional", "--mesh", "coarse", "--json"],
                         capture_output=True, text=True, check=True, timeout=120)
    info = json.loads(out.stdout)
    assert info["source"] == "cache"
    assert Path(info["path"]) == surface.path and surface.path.parent == folder


def test_a_corrupt_or_foreign_cache_entry_is_a_miss(surface_cache, tmp_path: Path) -> None:
    _, surface = surface_cache
    spec = surface.spec
    shutil.copy(surface.path, tmp_path / surface.path.name)
    assert read_surface(spec, tmp_path) is not None
    data = (tmp_path / surface.path.name).read_bytes()
    (tmp_path / surface.path.name).write_bytes(data[: len(data) // 2])  # cut short
    assert read_surface(spec, tmp_path) is None
    (tmp_path / surface.path.name).write_bytes(b"not an npz at all")
    assert read_surface(spec, tmp_path) is None
    # an entry of the right name whose grid differs (hand-edited, or a key collision)
    other = SurfaceSpec(spec.bat, spec.ball, spec.mesh, spec.grid, spec.n_modes, spec.options)
    with np.load(surface.path) as d:
        np.savez(tmp_path / surface.path.name, table=d["table"][:-1],
                 locations_m=d["locations_m"][:-1], speeds_m_s=d["speeds_m_s"])
    assert read_surface(other, tmp_path) is None


def test_the_key_follows_what_the_numbers_depend_on() -> None:
    bat, ball = load_bat("ash"), load_ball("traditional")
    base = SurfaceSpec(bat, ball, "coarse", surface_grid(bat))
    assert base.key() == SurfaceSpec(load_bat("ash"), load_ball("traditional"), "coarse",
                                     surface_grid(bat)).key()
    assert base.key() != SurfaceSpec(bat, ball, "default", surface_grid(bat)).key()
    assert base.key() != SurfaceSpec(bat, load_ball("synthetic"), "coarse",
                                     surface_grid(bat)).key()
    assert base.key() != SurfaceSpec(bat, ball, "coarse", surface_grid(bat), n_modes=40).key()


def test_grid_covers_the_asked_domain() -> None:
    for name in ("ash", "aluminum", "reinforced-carbon"):
        bat = load_bat(name)
        g = surface_grid(bat)
        assert g.locations_m[0] == 0.250 and g.locations_m[-1] < bat.length_m
        v_max = 60.0 + swing_omega(bat, 35.0) * (g.locations_m[-1] - bat.pivot_m)
        assert g.speeds_m_s[0] <= 26.0 and g.speeds_m_s[-1] >= v_max
        ratios = np.diff(np.log(g.speeds_m_s))
        assert np.all(ratios <= math.log(1.21) + 1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("bat_name", sorted(p.stem for p in
                                            (Path(__file__).parents[1] / "solver" / "data"
                                             / "bats").glob("*.toml")))
def test_every_catalogue_bat_holds_the_targets(bat_name: str, tmp_path: Path) -> None:
    # As the ash test (same targets and reasons), for every bat of the catalogue (hollow
    # bats: the hoop mode in series), each on its own freshly built surface.
    from machine.plant.impactsurface import load_surface

    bat, ball = load_bat(bat_name), load_ball("traditional")
    surface = load_surface(bat, ball, "coarse", tmp_path, workers=2)
    contacts = random_contacts(surface, 40, seed=11)
    worst = compare(surface, contacts, direct_results(surface, contacts, workers=2))
    print(bat_name, *worst.lines(), sep="\n")  # noqa: T201 - shown with pytest -s
    assert worst.hit[0] <= 1.0
    assert worst.impulse[0] <= 1.0
    assert worst.omega[0] <= 1.0
    assert worst.peak_median <= 0.01
    assert worst.peak[1] <= 0.06
