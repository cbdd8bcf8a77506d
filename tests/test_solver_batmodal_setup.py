"""bat_modal's per-location set-up: the pinned band and the ring's per-bat part.

These are copies and re-orderings of the arithmetic bat_modal did before (bandeig.sub_band,
the ring made from the bat's tables at each call), so they are checked to the bit, not to a
tolerance.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from solver.bandeig import lowest_eigenpairs, sub_band
from solver.bandeig_kernels import half_bandwidth
from solver.bat import load_bat
from solver.batmodal import HOOP_BANDWIDTH, _hoop_modes, _hoop_order, _pinned, _ring, bat_modal
from solver.beam import location_beam
from solver.grip import Grip
from solver.hoop import barrel_ring, ring_at
from solver.section import section


@pytest.mark.parametrize("dof", [0, 1, 2, 3, 4, 37, 38, 190, 194, 195])
def test_the_pinned_band_is_sub_bands_to_the_bit(dof: int) -> None:
    """_pinned(band, dof) is sub_band's band of every DOF but dof: at the ends, next to
    them and inside (rows above dof reach past it by up to three diagonals)."""
    beam = location_beam(load_bat("aluminum"), 96, 0.6543)
    for band in (beam.k_band, beam.m_band):
        keep = np.delete(np.arange(band.shape[0]), dof)
        assert _pinned(band, dof).tobytes() == sub_band(band, keep).tobytes()


def test_the_ring_kept_per_bat_gives_hoop_modes_mode_to_the_bit() -> None:
    """ring_at(location, the bat's Ring) is the ring made from the bat's tables at each
    point, on and off the barrel."""
    bat = dataclasses.replace(load_bat("aluminum"), barrel_model="ring")
    xs = np.linspace(0.0, bat.length_m, 861)
    tables = (xs, bat.diameter(xs), bat.wall(xs), bat.material.E1, bat.material.density)
    for loc in np.linspace(0.3, bat.length_m, 29):
        assert ring_at(float(loc), _ring(bat)) == ring_at(float(loc), barrel_ring(*tables))


@pytest.mark.parametrize("name", ["ash", "aluminum", "reinforced"])
def test_a_sections_outer_radius_is_half_the_bats_diameter_to_the_bit(name: str) -> None:
    """section reads its r_outer off the outermost layer it made (a sleeve's, the wall's or
    the wood's): half the bat's diameter there, the value it computed again before."""
    bat = load_bat(name)
    x = np.linspace(0.0, bat.length_m, 301)
    for discrete in (False, True):
        assert section(bat, x, discrete).r_outer.tobytes() == (0.5 * bat.diameter(x)).tobytes()


HOLLOW = [name for name in sorted(p.stem for p in (Path(__file__).parents[1] / "solver" / "data"
                                                  / "bats").glob("*.toml"))
          if load_bat(name).hollow]


@pytest.mark.parametrize("name", HOLLOW)
def test_the_ring_pencils_band_is_no_wider_than_hoop_bandwidth(name: str) -> None:
    """_hoop_modes gathers the ring pencil's band at HOOP_BANDWIDTH diagonals and drops
    anything wider: every catalogue hollow bat's pencil, pinned and on grips, over the
    barrel, reaches no further in the order it is solved in (so nothing is dropped), and
    its eigenpairs are lowest_eigenpairs' (which measures the width), to the bit."""
    bat = dataclasses.replace(load_bat(name), barrel_model="ring")
    (x_a, x_b) = _ring(bat).barrel_m
    for loc in np.linspace(x_a, x_b, 8)[1:-1]:
        for grip in (None, Grip(3e4)):
            modal = bat_modal(bat, float(loc), 20, 96, grip)
            assert modal.hoop is not None  # on the barrel: the ring's pencil
            contact_w = 2 * modal.impact_node
            _, dofs = _hoop_order(modal.free, contact_w)
            for a in (modal.K_full, modal.M_full):
                assert half_bandwidth(a, dofs) <= HOOP_BANDWIDTH
            count = len(modal.omega)
            vals, vecs = _hoop_modes(modal.K_full, modal.M_full, count, modal.free, contact_w)
            order, _ = _hoop_order(modal.free, contact_w)
            ref_vals, ref = lowest_eigenpairs(modal.K_full, modal.M_full, count, dofs=dofs)
            ref_vecs = np.empty_like(ref)
            ref_vecs[order] = ref
            assert vals.tobytes() == ref_vals.tobytes() and vecs.tobytes() == ref_vecs.tobytes()
