"""bat_modal's per-location set-up: the pinned band and the ring's per-bat part.

These are copies and re-orderings of the arithmetic bat_modal did before (bandeig.sub_band,
hoop.hoop_mode from the tables), so they are checked to the bit, not to a tolerance.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from solver.bandeig import sub_band
from solver.bat import load_bat
from solver.batmodal import _pinned, _ring
from solver.beam import location_beam
from solver.hoop import hoop_mode, ring_at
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
    """ring_at(location, the bat's Ring) is hoop_mode from the bat's tables at each point,
    on and off the barrel."""
    bat = dataclasses.replace(load_bat("aluminum"), barrel_model="ring")
    xs = np.linspace(0.0, bat.length_m, 861)
    tables = (xs, bat.diameter(xs), bat.wall(xs), bat.material.E1, bat.material.density)
    for loc in np.linspace(0.3, bat.length_m, 29):
        assert ring_at(float(loc), _ring(bat)) == hoop_mode(float(loc), *tables)


@pytest.mark.parametrize("name", ["ash", "aluminum", "reinforced"])
def test_a_sections_outer_radius_is_half_the_bats_diameter_to_the_bit(name: str) -> None:
    """section reads its r_outer off the outermost layer it made (a sleeve's, the wall's or
    the wood's): half the bat's diameter there, the value it computed again before."""
    bat = load_bat(name)
    x = np.linspace(0.0, bat.length_m, 301)
    for discrete in (False, True):
        assert section(bat, x, discrete).r_outer.tobytes() == (0.5 * bat.diameter(x)).tobytes()
