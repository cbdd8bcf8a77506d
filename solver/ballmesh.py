"""Axisymmetric (r-z) O-grid mesh of a solid sphere: 4-node quads on the half-disc r >= 0.

The half-disc is a core (a half-square with slightly bulged sides, filled by transfinite
interpolation) surrounded by a ring of 4n x m quads that runs from the south pole
(r = 0, z = -R) to the north pole along the surface. A conformal map of the disc onto itself
then shrinks the elements near the south pole, where the ball meets the target, and grows
those near the north pole, without changing any element's angles.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .errors import ModelError

# level -> (n, m): n elements along the core's half-width (4n along the surface arc),
# m layers in the ring. m ~ 0.6 n keeps the ring's quads close to square.
LEVELS: dict[str, tuple[int, int]] = {"coarse": (6, 4), "default": (10, 6), "fine": (16, 10)}
MESH_NAMES: tuple[str, ...] = tuple(LEVELS)  # coarse to fine; the CLI's --mesh choices

CORE_HALF_WIDTH = 0.45  # core half-square side over R: 0.45 keeps the 45-degree ring quads fat
CORE_BULGE = 0.3  # blend of the core's sides toward their circumscribed circle (0 = square)
# Grading toward the contact point: elements at the south pole are (1-a)/(1+a) = 0.54 of the
# ungraded size. At 1-3 m/s the Hertz patch (radius ~5-7 mm) then spans 3-5 surface nodes on
# the default mesh, and default and fine agree on its peak force to 0.5 %; it costs ~45 % more
# steps than no grading.
POLE_GRADING = 0.3


@dataclass(frozen=True)
class BallMesh:
    """A meshed half-disc of radius radius_m (m); arrays read-only.

    nodes: (n, 2) float64 (r, z) in m, C-contiguous, centre at the origin.
    elements: (ne, 4) int32 node indices, counter-clockwise in the (r, z) plane.
    surface: (ns,) int32 surface nodes, from the south pole (z = -R) to the north pole.
    axis: (na,) int32 nodes on the symmetry axis r = 0.
    """

    level: str
    radius_m: float
    nodes: np.ndarray
    elements: np.ndarray
    surface: np.ndarray
    axis: np.ndarray

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(self.nodes.shape[0])

    @property
    def n_elements(self) -> int:
        """Number of elements."""
        return int(self.elements.shape[0])

    def ring_integrals(self) -> np.ndarray:
        """(n,) int N_a r dA per node (m^3, per radian), by 2x2 Gauss (exact for bilinear r)."""
        out = np.zeros(self.n_nodes)
        xe = self.nodes[self.elements]  # (ne, 4, 2)
        g = 1.0 / math.sqrt(3.0)
        for xi, eta in ((-g, -g), (g, -g), (g, g), (-g, g)):
            shape = 0.25 * np.array(
                [
                    (1 - xi) * (1 - eta),
                    (1 + xi) * (1 - eta),
                    (1 + xi) * (1 + eta),
                    (1 - xi) * (1 + eta),
                ]
            )
            d_xi = 0.25 * np.array([-(1 - eta), (1 - eta), (1 + eta), -(1 + eta)])
            d_eta = 0.25 * np.array([-(1 - xi), -(1 + xi), (1 + xi), (1 - xi)])
            jac = (xe[:, :, 0] @ d_xi) * (xe[:, :, 1] @ d_eta) - (xe[:, :, 0] @ d_eta) * (
                xe[:, :, 1] @ d_xi
            )
            r = xe[:, :, 0] @ shape
            np.add.at(out, self.elements, (r * jac)[:, None] * shape[None, :])
        return out

    def volume_m3(self) -> float:
        """Volume of the meshed solid of revolution (m^3); a little under 4/3 pi R^3."""
        return 2.0 * math.pi * float(self.ring_integrals().sum())

    def lumped_mass(self, mass_kg: float) -> np.ndarray:
        """(n,) row-sum lumped nodal masses per radian (kg/rad) summing to mass_kg / 2 pi.

        The density is the ball's mass over the meshed volume, so the FE ball weighs what
        the real one does (the polygonal mesh is ~0.1-0.6 % smaller than the sphere).
        """
        ring = self.ring_integrals()
        return ring * (mass_kg / (2.0 * math.pi * ring.sum()))

    def corner_jacobians(self) -> np.ndarray:
        """(ne, 4) cross products of the two edges at each corner over the element area (-)."""
        xe = self.nodes[self.elements]
        nxt = np.roll(xe, -1, axis=1) - xe
        prv = np.roll(xe, 1, axis=1) - xe
        cross = nxt[..., 0] * prv[..., 1] - nxt[..., 1] * prv[..., 0]
        return cross / element_areas(self.nodes, self.elements)[:, None]

    def aspect_ratios(self) -> np.ndarray:
        """(ne,) longest over shortest edge of each element (-)."""
        xe = self.nodes[self.elements]
        edges = np.linalg.norm(np.roll(xe, -1, axis=1) - xe, axis=2)
        return edges.max(axis=1) / edges.min(axis=1)


def element_areas(nodes: np.ndarray, elements: np.ndarray) -> np.ndarray:
    """(ne,) signed areas (m^2) of quads, positive when counter-clockwise."""
    x = nodes[elements]
    return 0.5 * (
        (x[:, 2, 0] - x[:, 0, 0]) * (x[:, 3, 1] - x[:, 1, 1])
        - (x[:, 3, 0] - x[:, 1, 0]) * (x[:, 2, 1] - x[:, 0, 1])
    )


def _core_boundary(n: int, half_width: float) -> np.ndarray:
    """(4n+1, 2) points on the core's outline from (0, -s) round to (0, s), sides bulged."""
    s = half_width
    steps = np.arange(n + 1) / n * s
    bottom = np.column_stack([steps, np.full(n + 1, -s)])
    right = np.column_stack([np.full(2 * n + 1, s), np.linspace(-s, s, 2 * n + 1)])
    top = np.column_stack([steps[::-1], np.full(n + 1, s)])
    square = np.vstack([bottom, right[1:], top[1:]])
    radius = np.linalg.norm(square, axis=1)
    # Move each point along its ray toward the circle through the corners: the corners stay,
    # the mid-sides bulge, and the ring's quads near 45 degrees are less skewed.
    target = (1.0 - CORE_BULGE) * radius + CORE_BULGE * s * math.sqrt(2.0)
    return square * (target / radius)[:, None]


def _toward_south_pole(nodes: np.ndarray, radius_m: float, alpha: float) -> np.ndarray:
    """Conformal map of the disc onto itself that shrinks elements near z = -R.

    With zeta = (r + i z)/R, f(zeta) = (zeta - i alpha)/(1 + i alpha zeta) keeps the circle,
    the axis r = 0 and every angle (so the element quality), and scales lengths by
    (1 - alpha)/(1 + alpha) at the south pole (the contact point) and by the inverse at the
    north pole.
    """
    zeta = (nodes[:, 0] + 1j * nodes[:, 1]) / radius_m
    mapped = (zeta - 1j * alpha) / (1.0 + 1j * alpha * zeta)
    out = np.column_stack([mapped.real, mapped.imag]) * radius_m
    out[nodes[:, 0] == 0.0, 0] = 0.0
    return out


def _build(level: str, radius_m: float) -> BallMesh:
    """Assemble nodes and elements for one level (see LEVELS)."""
    n, m = LEVELS[level]
    outline = _core_boundary(n, CORE_HALF_WIDTH) * radius_m
    # Core grid (n+1) x (2n+1): index [i, j], i along r, j along z.
    bottom = outline[: n + 1]
    right = outline[n : 3 * n + 1]
    top = outline[3 * n : 4 * n + 1][::-1]
    z_axis = np.linspace(outline[0, 1], outline[-1, 1], 2 * n + 1)
    left = np.column_stack([np.zeros(2 * n + 1), z_axis])
    u = (np.arange(n + 1) / n)[:, None, None]
    v = (np.arange(2 * n + 1) / (2 * n))[None, :, None]
    core = (
        (1 - v) * bottom[:, None, :]
        + v * top[:, None, :]
        + (1 - u) * left[None, :, :]
        + u * right[None, :, :]
        - (1 - u) * (1 - v) * bottom[0]
        - u * (1 - v) * bottom[-1]
        - (1 - u) * v * top[0]
        - u * v * top[-1]
    )
    core[0, :, 0] = 0.0  # exactly on the axis (TFI gives it up to round-off)
    core_id = np.arange((n + 1) * (2 * n + 1)).reshape(n + 1, 2 * n + 1)
    # Ring: index [i, j], i = 0..4n along the outline, j = 0..m outward; j = 0 is the core's.
    theta = -0.5 * math.pi + math.pi * np.arange(4 * n + 1) / (4 * n)
    arc = radius_m * np.column_stack([np.cos(theta), np.sin(theta)])
    arc[0, 0] = arc[-1, 0] = 0.0
    t = (np.arange(1, m + 1) / m)[None, :, None]
    ring = outline[:, None, :] + t * (arc - outline)[:, None, :]
    ring_id = np.empty((4 * n + 1, m + 1), dtype=np.int64)
    ring_id[: n + 1, 0] = core_id[:, 0]
    ring_id[n : 3 * n + 1, 0] = core_id[n, :]
    ring_id[3 * n :, 0] = core_id[::-1, 2 * n]
    first = core_id.size
    ring_id[:, 1:] = first + np.arange((4 * n + 1) * m).reshape(4 * n + 1, m)
    nodes = np.vstack([core.reshape(-1, 2), ring.reshape(-1, 2)])

    quads = []
    for i in range(n):
        for j in range(2 * n):
            quads.append(
                (core_id[i, j], core_id[i + 1, j], core_id[i + 1, j + 1], core_id[i, j + 1])
            )
    for i in range(4 * n):
        for j in range(m):
            quads.append(
                (ring_id[i, j + 1], ring_id[i + 1, j + 1], ring_id[i + 1, j], ring_id[i, j])
            )
    elements = np.array(quads, dtype=np.int32)
    nodes = np.ascontiguousarray(
        _toward_south_pole(nodes, radius_m, POLE_GRADING), dtype=np.float64
    )
    surface = ring_id[:, m].astype(np.int32)
    axis = np.flatnonzero(nodes[:, 0] == 0.0).astype(np.int32)
    for arr in (nodes, elements, surface, axis):
        arr.setflags(write=False)
    return BallMesh(level, radius_m, nodes, elements, surface, axis)


@functools.lru_cache(maxsize=16)
def ball_mesh(radius_m: float, level: str = "default") -> BallMesh:
    """The O-grid mesh of a sphere of radius radius_m (m) at a named refinement level."""
    if level not in LEVELS:
        allowed = ", ".join(MESH_NAMES)
        raise ModelError(f"unknown ball mesh level '{level}': use one of {allowed}")
    if not (math.isfinite(radius_m) and radius_m > 0.0):
        raise ModelError(f"ball radius {radius_m!r} m is not allowed: use a finite radius > 0")
    return _build(level, float(radius_m))
