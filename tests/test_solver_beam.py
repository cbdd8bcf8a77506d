"""Timoshenko beam FE against analytic frequencies of uniform beams; bat modes in range."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from solver.bandeig import lower_band
from solver.bandeig_kernels import half_bandwidth
from solver.bat import load_bat
from solver.beam import (
    SCALAR_ELEMENTS,
    SNAP_M,
    _summed,
    assemble,
    bending_frequencies,
    element_masses,
    element_stiffnesses,
    location_beam,
    node_positions,
    uniform_beam,
)
from solver.section import section

from .conftest import cylinder


def euler_bernoulli_hz(beta_l: float, bat, length: float) -> float:
    """f = (beta L)^2 / (2 pi L^2) sqrt(EI / rhoA) for a uniform beam."""
    sec = section(bat, [length / 2])
    return beta_l**2 / (2 * math.pi * length**2) * math.sqrt(sec.EI[0] / sec.rhoA[0])


def test_free_free_uniform_slender_beam() -> None:
    # L/d = 200, isotropic (E/G = 2.6): shear and rotary inertia lower the third mode by
    # (beta r_g)^2 (1 + E/kG) / 2 ~ 0.04 %, so Euler-Bernoulli's beta L roots hold to 0.5 %.
    bat = cylinder(4.3, 860.0, pivot_mm=75.0, material="aluminum")
    model = assemble(bat, node_positions(bat, n_elements=80))
    got = bending_frequencies(model, None, count=3)
    expected = [euler_bernoulli_hz(b, bat, 0.86) for b in (4.730041, 7.853205, 10.995608)]
    assert got == pytest.approx(expected, rel=5e-3)


def test_pinned_free_uniform_slender_beam() -> None:
    # Hinged at one end, free at the other: tan(bL) = tanh(bL), bL = 3.9266, 7.0686, 10.2102.
    bat = cylinder(4.3, 860.0, pivot_mm=0.0, material="aluminum")
    model = assemble(bat, node_positions(bat, n_elements=80))
    got = bending_frequencies(model, 0.0, count=3)
    expected = [euler_bernoulli_hz(b, bat, 0.86) for b in (3.926602, 7.068583, 10.210176)]
    assert got == pytest.approx(expected, rel=5e-3)


def timoshenko_simply_supported_hz(bat, length: float, n: int) -> float:
    """Closed-form n-th frequency of a simply supported uniform Timoshenko beam (lower root)."""
    sec = section(bat, [length / 2])
    k = n * math.pi / length
    ei, kga, ra, ri = sec.EI[0], sec.kGA[0], sec.rhoA[0], sec.rhoI[0]
    # det [[kGA k^2 - rhoA w2, -kGA k], [-kGA k, EI k^2 + kGA - rhoI w2]] = 0
    a = ra * ri
    b = -(ra * (ei * k**2 + kga) + ri * kga * k**2)
    c = kga * k**2 * (ei * k**2 + kga) - (kga * k) ** 2
    w2 = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
    return math.sqrt(w2) / (2 * math.pi)


def test_simply_supported_thick_timoshenko_beam() -> None:
    # L/d = 5 (ash, E/G ~ 13): shear lowers f well below Euler-Bernoulli; the exact
    # Timoshenko element must follow the closed form to 0.5 % with 80 elements.
    bat = cylinder(172.0, 860.0, pivot_mm=0.0)
    model = assemble(bat, node_positions(bat, n_elements=80))
    got = bending_frequencies(model, (0.0, 0.86), count=3)
    expected = [timoshenko_simply_supported_hz(bat, 0.86, n) for n in (1, 2, 3)]
    assert got == pytest.approx(expected, rel=5e-3)
    eb = euler_bernoulli_hz(math.pi, bat, 0.86)
    assert got[0] < 0.9 * eb


def test_mesh_convergence_of_ash_modes() -> None:
    # Doubling the elements changes the first three bat modes by < 0.2 %.
    bat = load_bat("ash")
    f1 = bending_frequencies(assemble(bat, node_positions(bat, 96)), None, 3)
    f2 = bending_frequencies(assemble(bat, node_positions(bat, 192)), None, 3)
    assert f1 == pytest.approx(f2, rel=2e-3)


def test_ash_first_mode_near_literature() -> None:
    # Literature puts a 34 in wood bat's first free-free mode near 170 Hz (150-180 Hz
    # measured across bats, docs/physics.md §13). Our ash profile (fitted to Table 1
    # and Table 5 at 640 kg/m^3, a thin 22.7 mm handle) gives 149 Hz: 12 % below 170.
    # The band asserted is the model's honest figure, +/-3 Hz.
    f = bending_frequencies(assemble(load_bat("ash"), node_positions(load_bat("ash"))), None, 3)
    assert f[0] == pytest.approx(149.0, abs=3.0)
    # The ratios of the higher modes follow a bat's, ~3.3-3.6x and ~6-7x (177/583/1179 Hz).
    assert 3.0 < f[1] / f[0] < 3.8 and 5.5 < f[2] / f[0] < 7.5


def test_mass_matrix_carries_the_bat_mass() -> None:
    # A rigid translation u = 1 must see the bat's whole mass: 1^T M 1 over w DOFs.
    bat = load_bat("aluminum")
    model = assemble(bat, node_positions(bat))
    ones = np.zeros(model.M.shape[0])
    ones[0::2] = 1.0
    from solver.inertia import mass_properties

    assert ones @ model.M @ ones == pytest.approx(mass_properties(bat).mass_kg, rel=1e-3)


@pytest.mark.parametrize("name", ["ash", "aluminum"])
def test_a_locations_mesh_from_the_uniform_one_is_assembled_to_the_bit(name: str) -> None:
    """location_beam edits the uniform mesh (copies its elements, integrates only the
    location's run again): K, M, their bands and the element arrays are those of a whole
    assembly, to the bit, at a point inside an element, on a grid node,
    near one (which the mesh then drops), at the pivot and at the barrel's end; aluminum has
    point masses at the knob and the end cap."""
    bat = load_bat(name)
    h = bat.length_m / 96
    for loc in (0.6123, 70 * h, 70 * h + 0.2 * h, bat.pivot_m, bat.length_m - 0.1 * h,
                bat.length_m - 1e-7, bat.pivot_m + 1e-9, bat.length_m - 2 * SNAP_M):
        whole = assemble(bat, node_positions(bat, 96, extra=(loc,)))
        # The bands the modes are solved on are K's and M's own entries, to the bit.
        assert np.array_equal(whole.k_band, lower_band(whole.K, 3))
        assert np.array_equal(whole.m_band, lower_band(whole.M, 3))
        assert half_bandwidth(whole.K, np.arange(len(whole.K))) == 3
        # location_beam edits the uniform model (its nodes, elements and band rows): the
        # same model, bands included, to the bit.
        edited = location_beam(bat, 96, loc)
        for f in ("x", "EI", "kGA", "k_el", "m_el", "k_band", "m_band", "K", "M"):
            assert getattr(edited, f).tobytes() == getattr(whole, f).tobytes(), (loc, f)
        assert edited.point_masses == whole.point_masses


def test_a_few_elements_matrices_on_floats_are_the_arrays_ones_to_the_bit() -> None:
    """element_stiffnesses and element_masses make up to SCALAR_ELEMENTS elements on floats,
    more as arrays: the same operations, so each element's matrices do not depend on how
    many are made with it (a location's elements and the uniform mesh's agree)."""
    rng = np.random.default_rng(3)
    n = 3 * SCALAR_ELEMENTS
    length = rng.uniform(0.002, 0.02, n)
    ei, kga = rng.uniform(10.0, 1e4, n), rng.uniform(1e5, 1e8, n)
    rho_a, rho_i = rng.uniform(0.1, 3.0, n), rng.uniform(1e-6, 1e-3, n)
    phi = 12.0 * ei / (kga * length**2)
    many_k, many_m = element_stiffnesses(length, ei, kga), element_masses(length, rho_a, rho_i,
                                                                          phi)
    for i in range(0, n, SCALAR_ELEMENTS):
        few = slice(i, i + SCALAR_ELEMENTS)
        assert element_stiffnesses(length[few], ei[few], kga[few]).tobytes() == \
            many_k[few].tobytes()
        assert element_masses(length[few], rho_a[few], rho_i[few], phi[few]).tobytes() == \
            many_m[few].tobytes()


def test_element_matrices_are_the_written_out_entries() -> None:
    """element_stiffnesses/element_masses (gathered from their distinct values) against the
    matrices written entry by entry (Friedman & Kosmatka's forms), to the bit, and symmetric."""
    length, ei, kga, rho_a, rho_i = 0.01, 250.0, 4e6, 0.6, 2e-5
    phi = 12.0 * ei / (kga * length**2)
    c, L = ei / (length**3 * (1.0 + phi)), length  # noqa: N806
    k = c * np.array([[12.0, 6 * L, -12.0, 6 * L], [6 * L, (4 + phi) * L * L, -6 * L,
                                                     (2 - phi) * L * L],
                      [-12.0, -6 * L, 12.0, -6 * L], [6 * L, (2 - phi) * L * L, -6 * L,
                                                      (4 + phi) * L * L]])
    p, p2 = phi, phi * phi
    mt, mr = rho_a * L / (210.0 * (1 + p) ** 2), rho_i / (30.0 * (1 + p) ** 2 * L)
    t11, t13 = 70 * p2 + 147 * p + 78, 35 * p2 + 63 * p + 27
    t12, t14 = (35 * p2 + 77 * p + 44) * L / 4, -(35 * p2 + 63 * p + 26) * L / 4
    t22, t24 = (7 * p2 + 14 * p + 8) * L * L / 4, -(7 * p2 + 14 * p + 6) * L * L / 4
    r12, r22, r24 = (3 - 15 * p) * L, (10 * p2 + 5 * p + 4) * L * L, (5 * p2 - 5 * p - 1) * L * L
    trans = mt * np.array([[t11, t12, t13, t14], [t12, t22, -t14, t24],
                           [t13, -t14, t11, -t12], [t14, t24, -t12, t22]])
    rot = mr * np.array([[36.0, r12, -36.0, r12], [r12, r22, -r12, r24],
                         [-36.0, -r12, 36.0, -r12], [r12, r24, -r12, r22]])
    got_k = element_stiffnesses(np.array([length]), np.array([ei]), np.array([kga]))[0]
    got_m = element_masses(np.array([length]), np.array([rho_a]), np.array([rho_i]),
                           np.array([phi]))[0]
    assert np.array_equal(got_k, k) and np.array_equal(got_k, got_k.T)
    assert np.array_equal(got_m, trans + rot) and np.array_equal(got_m, got_m.T)


@pytest.mark.parametrize("name", ["ash", "aluminum"])
def test_a_cached_modal_models_beam_is_read_only(name: str) -> None:
    # bat_modal's models are kept and shared (a session's shots, a study's points): their
    # beam's arrays, from which K and M are summed on first use, must refuse writes.
    from solver.batmodal import bat_modal

    beam = bat_modal(load_bat(name), 0.70).beam
    for field in ("x", "EI", "kGA", "k_el", "m_el"):
        arr = getattr(beam, field)
        assert not arr.flags.writeable, field
        with pytest.raises(ValueError, match="read-only"):
            arr.flat[0] = 0.0


def test_no_elements_give_empty_matrices() -> None:
    """element_stiffnesses and element_masses of no elements: (0, 4, 4), not an error."""
    e = np.zeros(0)
    assert element_stiffnesses(e, e, e).shape == (0, 4, 4)
    assert element_masses(e, e, e, e).shape == (0, 4, 4)


def test_an_array_smaller_than_the_model_is_refused_not_written_past() -> None:
    """add_to and _summed sum through strided views that numpy does not bounds-check: an
    array smaller than (2n, 2n) is refused with its shape named, and nothing around the
    view it was (a corner of a larger array) is written."""
    beam = uniform_beam(load_bat("ash"), 96)
    n = len(beam.x)
    big_k, big_m = np.zeros((300, 300)), np.zeros((300, 300))
    with pytest.raises(ValueError, match=r"k of shape \(10, 10\) is smaller than the model's "
                                         rf"\(2n, 2n\) = \({2 * n}, {2 * n}\)"):
        beam.add_to(big_k[:10, :10], big_m[:10, :10])
    with pytest.raises(ValueError, match=r"m of shape \(10, 300\)"):
        beam.add_to(big_k, big_m[:10])
    with pytest.raises(ValueError, match=r"out of shape \(10, 10\)"):
        _summed(n, beam.k_el, big_k[:10, :10])
    with pytest.raises(ValueError, match=r"blocks of shape"):
        _summed(n - 1, beam.k_el, big_k[: 2 * n - 2, : 2 * n - 2])
    assert not big_k.any() and not big_m.any()
    beam.add_to(big_k, big_m)  # a larger array: its leading block, K's entries
    assert big_k[: 2 * n, : 2 * n].tobytes() == beam.K.tobytes() and not big_k[2 * n:].any()


def _fresh(name: str) -> object:
    """A catalogue bat under a name of its own: caches keyed by the bat start empty for it."""
    bat = load_bat(name)
    return dataclasses.replace(bat, name=f"{bat.name}-uncached")


def test_a_location_on_a_node_leaves_the_kept_uniform_model_as_it_was() -> None:
    """At a location that is a node already (a grid point, the pivot), bat_modal's beam is a
    model of its own over the uniform one's arrays (the same numbers, no copies), so that
    the K and M its K_full makes (~0.6 MB) are not kept on the cached uniform model."""
    from solver.batmodal import bat_modal

    bat = _fresh("ash")
    base = uniform_beam(bat, 96)
    for loc in (float(base.x[70]), bat.pivot_m):
        modal = bat_modal(bat, loc, 10)
        assert modal.beam is not base and modal.beam.x is base.x and modal.beam.k_el is base.k_el
        modal.K_full, modal.M_full  # noqa: B018 - made and kept on the modal's beam
        assert "K" in modal.beam.__dict__ and "M" in modal.beam.__dict__
        assert "K" not in base.__dict__ and "M" not in base.__dict__


@pytest.mark.parametrize(("name", "where"), [("ash", "end"), ("aluminum", "end"),
                                             ("aluminum", "end cap"), ("ash", "pivot")])
def test_a_location_next_to_a_kept_node_is_that_node(name: str, where: str) -> None:
    """A location within SNAP_M of a node every mesh keeps (the barrel's end, a point mass,
    the pivot) is that node: no sliver element between the two (at 0.1 um from the end it
    moved ash's f2 from 117.5 Hz to 98.5 Hz, at 1 nm every mode to 0 Hz). The beam-only
    modes are then the node's own, to the bit; a location 2 SNAP_M away keeps its node."""
    from solver.batmodal import bat_modal

    bat = dataclasses.replace(load_bat(name), barrel_model="none")  # the beam alone
    node = {"end": bat.length_m, "pivot": bat.pivot_m,
            "end cap": next((p.x_m for p in bat.point_masses if p.name == "end cap"), None)}[where]
    at = bat_modal(bat, node, 10)
    for d in (1e-7, -1e-7, 1e-9, SNAP_M):
        loc = node + d
        if not 0.0 <= loc <= bat.length_m:
            continue
        assert node_positions(bat, 96, extra=(loc,)).tobytes() == at.beam.x.tobytes()
        near = bat_modal(bat, loc, 10)
        assert near.beam.x.tobytes() == at.beam.x.tobytes()
        assert near.omega.tobytes() == at.omega.tobytes()
        assert near.shapes.tobytes() == at.shapes.tobytes()
    apart = node - 2 * SNAP_M if where == "end" else node + 2 * SNAP_M
    assert apart in node_positions(bat, 96, extra=(apart,))


@pytest.mark.parametrize("loc", [-1e-3, 0.861, math.nan, math.inf])
def test_a_location_off_the_bat_is_refused(loc: float) -> None:
    """bat_modal refuses a location outside 0..length (ash: 860 mm), naming it and the range."""
    from solver.batmodal import bat_modal
    from solver.errors import ModelError

    with pytest.raises(ModelError, match=r"impact location .* mm is off the bat 'ash': use 0 "
                                         r"to 860 mm from the knob"):
        bat_modal(load_bat("ash"), loc)
