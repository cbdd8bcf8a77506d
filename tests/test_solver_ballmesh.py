"""The ball's axisymmetric O-grid: geometry, quality, lumped mass."""

from __future__ import annotations

import math

import numpy as np
import pytest

from solver.ball import load_ball
from solver.ballmesh import LEVELS, ball_mesh, element_areas
from solver.errors import ModelError

BALL = load_ball("traditional")
R = BALL.radius_m


@pytest.mark.parametrize("level", list(LEVELS))
def test_mesh_arrays_and_quality(level: str) -> None:
    mesh = ball_mesh(R, level)
    assert mesh.nodes.dtype == np.float64 and mesh.nodes.flags.c_contiguous
    assert mesh.nodes.shape == (mesh.n_nodes, 2)
    assert mesh.elements.dtype == np.int32 and mesh.elements.shape[1] == 4
    # Every node belongs to an element and no two nodes coincide.
    assert np.unique(mesh.elements).size == mesh.n_nodes
    assert np.unique(np.round(mesh.nodes / (1e-9 * R)), axis=0).shape[0] == mesh.n_nodes
    # Counter-clockwise and convex everywhere: each corner's Jacobian is well above zero
    # (1 for a parallelogram); a skewed or folded quad would show < 0.5.
    assert np.all(element_areas(mesh.nodes, mesh.elements) > 0)
    assert mesh.corner_jacobians().min() > 0.6
    assert mesh.aspect_ratios().max() < 2.5
    # Surface nodes lie on the sphere and run from the south pole to the north pole.
    surf = mesh.nodes[mesh.surface]
    assert np.linalg.norm(surf, axis=1) == pytest.approx(R, rel=1e-12)
    assert surf[0, 1] == pytest.approx(-R) and surf[-1, 1] == pytest.approx(R)
    assert np.all(np.diff(np.arctan2(surf[:, 1], surf[:, 0])) > 0)
    assert np.all(mesh.nodes[:, 0] >= 0) and np.all(mesh.nodes[mesh.axis, 0] == 0.0)


def test_south_pole_is_finer() -> None:
    # The conformal grading makes the surface spacing at the contact point (1-a)/(1+a) of
    # that at the north pole's, (1-a)^2/(1+a)^2 = 0.29 for a = 0.3.
    surf = ball_mesh(R, "default").nodes[ball_mesh(R, "default").surface]
    steps = np.linalg.norm(np.diff(surf, axis=0), axis=1)
    assert steps[0] / steps[-1] == pytest.approx((0.7 / 1.3) ** 2, rel=0.05)


def test_volume_converges_and_mass_is_the_balls() -> None:
    sphere = 4.0 / 3.0 * math.pi * R**3
    shortfalls = [1 - ball_mesh(R, level).volume_m3() / sphere for level in LEVELS]
    # Chords under the arc lose volume ~ h^2: small, positive and shrinking with refinement.
    assert 0 < shortfalls[2] < shortfalls[1] < shortfalls[0] < 0.01
    for level in LEVELS:
        mass = ball_mesh(R, level).lumped_mass(BALL.mass_kg)
        assert np.all(mass > 0)
        assert 2 * math.pi * mass.sum() == pytest.approx(BALL.mass_kg, rel=1e-12)


def test_lumped_mass_matches_the_rings() -> None:
    # Row-sum masses, integrated by Gauss, must equal rho * int r dA for the whole disc: the
    # Pappus volume 2 pi x_c A of the polygonal half-disc, computed independently here.
    mesh = ball_mesh(R, "coarse")
    x = mesh.nodes[mesh.elements]
    # Exact int r dA of each quad by the shoelace formula for the first moment.
    xs, ys = x[..., 0], x[..., 1]
    xn, yn = np.roll(xs, -1, axis=1), np.roll(ys, -1, axis=1)
    cross = xs * yn - xn * ys
    first_moment = np.sum((xs + xn) * cross, axis=1) / 6.0
    assert mesh.ring_integrals().sum() == pytest.approx(first_moment.sum(), rel=1e-12)


def test_unknown_level_names_the_allowed_ones() -> None:
    with pytest.raises(ModelError, match="coarse, default, fine"):
        ball_mesh(R, "ultra")
