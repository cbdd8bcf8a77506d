"""Eqs 2-5 (sleeve thickness and braid angle) and the laminate modulus, by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.bat import load_bat
from solver.errors import ModelError
from solver.material import load_material
from solver.section import section
from solver.sleeve import (
    balanced_laminate_moduli,
    braid_angle,
    braided_thickness,
    ply_stiffness,
    rotated_stiffness,
    unidirectional_thickness,
)

GLASS = load_material("e-glass-epoxy")


def test_eq2_by_hand() -> None:
    # Table 4 e-glass: d0 = 35 mm, t0 = 0.60 mm. Over 25 mm: 35 * 0.6 / 25 = 0.84 mm.
    t = unidirectional_thickness(np.array([0.035, 0.025]), 0.035, 0.60e-3)
    assert t == pytest.approx([0.60e-3, 0.84e-3], rel=1e-12)


def test_eq3_to_5_by_hand() -> None:
    # d0 = 51 mm, theta0 = 45 deg. At d = 25.5 mm: sin(theta) = 0.5 sin 45 = 0.353553,
    # theta = 20.7048 deg; t = 0.28 * cos45 sin45 / (cos(theta) sin(theta))
    #   = 0.28 * 0.5 / (0.935414 * 0.353553) = 0.423320 mm.
    d = np.array([0.051, 0.0255])
    theta = braid_angle(d, 0.051, math.radians(45))
    assert np.degrees(theta) == pytest.approx([45.0, 20.7048], abs=1e-4)
    t = braided_thickness(d, 0.051, 0.28e-3, math.radians(45))
    assert t == pytest.approx([0.28e-3, 0.423320e-3], rel=1e-5)


def test_braid_cannot_close_past_90_degrees() -> None:
    with pytest.raises(ModelError, match="braid closes"):
        braid_angle(np.array([0.080]), 0.051, math.radians(45))


def test_rotated_stiffness_matches_textbook() -> None:
    # Qbar11 = Q11 c^4 + 2 (Q12 + 2 Q66) s^2 c^2 + Q22 s^4 (Jones, Mechanics of Composites).
    q = ply_stiffness(GLASS)
    th = math.radians(30)
    c, s = math.cos(th), math.sin(th)
    qb = rotated_stiffness(q, th)
    q11 = q[0, 0] * c**4 + 2 * (q[0, 1] + 2 * q[2, 2]) * s**2 * c**2 + q[1, 1] * s**4
    q66 = (q[0, 0] + q[1, 1] - 2 * q[0, 1] - 2 * q[2, 2]) * s**2 * c**2 + q[2, 2] * (s**4 + c**4)
    assert qb[0, 0] == pytest.approx(q11, rel=1e-12)
    assert qb[2, 2] == pytest.approx(q66, rel=1e-12)


def test_laminate_modulus_limits_and_45() -> None:
    # 0 deg: E1 and G12; 90 deg: E2. +/-45: Ex = Qb11 - Qb12^2 / Qb22 with
    # Qb11 = (Q11 + Q22 + 2 Q12 + 4 Q66) / 4, Qb12 = (Q11 + Q22 + 2 Q12 - 4 Q66) / 4;
    # for this e-glass 14.16 GPa (hand calculation in the note).
    ex, gxy = balanced_laminate_moduli(GLASS, np.array([0.0, math.pi / 2, math.pi / 4]))
    assert ex[0] == pytest.approx(GLASS.E1, rel=1e-12)
    assert gxy[0] == pytest.approx(GLASS.G12, rel=1e-12)
    assert ex[1] == pytest.approx(GLASS.E2, rel=1e-12)
    q = ply_stiffness(GLASS)
    b11 = (q[0, 0] + q[1, 1] + 2 * q[0, 1] + 4 * q[2, 2]) / 4
    b12 = (q[0, 0] + q[1, 1] + 2 * q[0, 1] - 4 * q[2, 2]) / 4
    assert ex[2] == pytest.approx(b11 - b12**2 / b11, rel=1e-12)
    assert ex[2] / 1e9 == pytest.approx(14.16, abs=0.01)


def test_braided_modulus_rises_toward_handle() -> None:
    # Fig 4: on the thinner handle the braid closes toward the axis, so E_L rises as d
    # falls (monotonically), and the sleeve thickens (Eq 4).
    bat = load_bat("reinforced-braided")
    s = bat.sleeves[0]
    d = bat.diameter(np.linspace(s.start_m, s.end_m, 200))
    order = np.argsort(d)
    e = s.moduli(d)[0][order]
    t = s.thickness(d)[order]
    assert np.all(np.diff(e) <= 0) and e[0] > 1.5 * e[-1]
    assert np.all(np.diff(t) <= 0)


def test_sleeve_layer_sum_by_hand() -> None:
    # Reinforced bat at 300 mm: wood core of radius r - t, glass annulus outside.
    bat = load_bat("reinforced")
    x = np.array([0.300])
    r = bat.diameter(x)[0] / 2
    t = 0.035 * 0.60e-3 / (2 * r)
    ei = 13.9e9 * math.pi * (r - t) ** 4 / 4 + 42.7e9 * math.pi * (r**4 - (r - t) ** 4) / 4
    rho_a = 640 * math.pi * (r - t) ** 2 + 1890 * math.pi * (r**2 - (r - t) ** 2)
    sec = section(bat, x)
    assert sec.EI[0] == pytest.approx(ei, rel=1e-12)
    assert sec.rhoA[0] == pytest.approx(rho_a, rel=1e-12)
    # The outer profile is unchanged: the wood is turned down under the sleeve.
    assert sec.r_outer[0] == pytest.approx(load_bat("ash").diameter(x)[0] / 2, rel=1e-12)


def test_discrete_regions_hold_means() -> None:
    # Four regions of equal length; inside each the thickness is constant.
    from solver.section import discrete_sleeve_fields, sleeve_fields

    bat = load_bat("reinforced-braided")
    s = bat.sleeves[0]
    edges = s.region_edges()
    assert len(edges) == 5 and np.allclose(np.diff(edges), (s.end_m - s.start_m) / 4)
    xs = np.linspace(edges[1] + 1e-4, edges[2] - 1e-4, 50)
    t, _, _ = discrete_sleeve_fields(bat, xs, 0)
    assert np.ptp(t) == 0.0
    fine = np.linspace(edges[1], edges[2], 2001)
    mean = np.trapezoid(sleeve_fields(bat, fine, 0)[0], fine) / (edges[2] - edges[1])
    assert t[0] == pytest.approx(mean, rel=1e-4)
