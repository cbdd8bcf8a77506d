"""Section properties along the bat, summed over its layers (core, wall, sleeves).

All arrays are indexed like the positions x (m from the knob); SI units.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .bat import Bat


@dataclass(frozen=True)
class Layer:
    """One annular layer at positions x: radii (m), moduli (Pa), density (kg/m^3)."""

    r_outer: np.ndarray
    r_inner: np.ndarray
    E: np.ndarray  # noqa: N815 - axial modulus
    G: np.ndarray  # noqa: N815 - transverse-shear modulus
    density: float
    nu: float


@dataclass(frozen=True)
class Section:
    """Section properties at x (m): A m^2, I m^4, rhoA kg/m, rhoI kg m, EI N m^2, kGA N."""

    x: np.ndarray
    A: np.ndarray  # noqa: N815
    I: np.ndarray  # noqa: N815, E741
    rhoA: np.ndarray  # noqa: N815
    rhoI: np.ndarray  # noqa: N815
    EI: np.ndarray  # noqa: N815
    kGA: np.ndarray  # noqa: N815
    r_outer: np.ndarray


def shear_coefficient(m: np.ndarray | float, nu: float) -> np.ndarray:
    """Cowper's shear coefficient of a hollow circle, m = r_inner / r_outer (0: solid)."""
    m = np.asarray(m, dtype=float)
    p = (1.0 + m**2) ** 2
    return 6.0 * (1.0 + nu) * p / ((7.0 + 6.0 * nu) * p + (20.0 + 12.0 * nu) * m**2)


def annulus(r_outer: np.ndarray, r_inner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Area (m^2) and second moment about a diameter (m^4) of an annulus."""
    area = np.pi * (r_outer**2 - r_inner**2)
    inertia = 0.25 * np.pi * (r_outer**4 - r_inner**4)
    return area, inertia


def sleeve_fields(bat: Bat, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thickness (m), E_L and shear modulus (Pa) of sleeve k at x; zero where it is absent."""
    sleeve = bat.sleeves[k]
    mask = sleeve.covers(x)
    t, e, g = np.zeros_like(x), np.zeros_like(x), np.zeros_like(x)
    if np.any(mask):
        d = bat.diameter(x[mask])
        t[mask] = sleeve.thickness(d)
        e[mask], g[mask] = sleeve.moduli(d)
    return t, e, g


def discrete_sleeve_fields(
    bat: Bat, x: np.ndarray, k: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sleeve k's thickness and moduli replaced by their means over each region.

    This is the paper's discretisation for its shell mesh: "mean values for the
    thickness and modulus of each region were used".
    """
    sleeve = bat.sleeves[k]
    t, e, g = np.zeros_like(x), np.zeros_like(x), np.zeros_like(x)
    edges = sleeve.region_edges()
    for i, (a, b) in enumerate(zip(edges[:-1], edges[1:], strict=True)):
        fine = np.linspace(a, b, 201)
        ft, fe, fg = sleeve_fields(bat, fine, k)
        last = i == len(edges) - 2
        mask = (x >= a) & ((x <= b) if last else (x < b))
        t[mask] = np.trapezoid(ft, fine) / (b - a)
        e[mask] = np.trapezoid(fe, fine) / (b - a)
        g[mask] = np.trapezoid(fg, fine) / (b - a)
    return t, e, g


def layers(bat: Bat, x: np.ndarray, discrete: bool = False) -> list[Layer]:
    """The bat's layers at x, outermost last; sleeves sit in wood turned down under them."""
    x = np.asarray(x, dtype=float)
    r_out = 0.5 * bat.diameter(x)
    mat = bat.material
    r_core_out = r_out.copy()
    sleeve_layers: list[Layer] = []
    for k in range(len(bat.sleeves)):
        t, e, g = (discrete_sleeve_fields if discrete else sleeve_fields)(bat, x, k)
        inner = r_core_out - t
        sleeve_layers.append(
            Layer(
                r_core_out,
                inner,
                e,
                g,
                bat.sleeves[k].material.density,
                bat.sleeves[k].material.nu12,
            )
        )
        r_core_out = inner
    r_core_in = r_out - bat.wall(x) if bat.hollow else np.zeros_like(x)
    core = Layer(
        r_core_out,
        np.minimum(r_core_in, r_core_out),
        np.full(x.shape, mat.E1),
        np.full(x.shape, mat.shear_axial),
        mat.density,
        mat.nu12,
    )
    return [core, *sleeve_layers[::-1]]


def section(bat: Bat, x: np.ndarray, discrete: bool = False,
            stack: list[Layer] | None = None) -> Section:
    """Section properties of the bat at x (m from the knob), summed over layers (stack:
    layers(bat, x, discrete) if already made)."""
    x = np.asarray(x, dtype=float)
    zero = np.zeros_like(x)
    a_sum, i_sum, ra, ri, ei, kga = (zero.copy() for _ in range(6))
    made = stack is None
    stack = layers(bat, x, discrete) if made else stack
    for layer in stack:
        area, inertia = annulus(layer.r_outer, layer.r_inner)
        ratio = np.divide(layer.r_inner, layer.r_outer, out=zero.copy(), where=layer.r_outer > 0)
        a_sum += area
        i_sum += inertia
        ra += layer.density * area
        ri += layer.density * inertia
        ei += layer.E * inertia
        kga += shear_coefficient(ratio, layer.nu) * layer.G * area
    # The outermost layer of layers' stack is bounded by the bat's surface, 0.5 d(x): the
    # same values (a stack from elsewhere may be another).
    r_outer = stack[-1].r_outer.copy() if made else 0.5 * bat.diameter(x)
    return Section(x, a_sum, i_sum, ra, ri, ei, kga, r_outer)


@lru_cache(maxsize=8)
def _legendre(order: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on [-1, 1], read-only (leggauss solves for them)."""
    xi, wi = np.polynomial.legendre.leggauss(order)
    xi.setflags(write=False)
    wi.setflags(write=False)
    return xi, wi


def gauss_points(edges: np.ndarray, order: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points and weights (m) on every interval between sorted edges."""
    return gauss_points_between(edges[:-1], edges[1:], order)


def gauss_points_between(a: np.ndarray, b: np.ndarray,
                         order: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points and weights (m) on the intervals (a[i], b[i]), `order` each.

    An interval's points depend on its own ends alone, so a subset of a mesh's intervals
    gets the same points (to the bit) as the whole mesh does.
    """
    xi, wi = _legendre(order)
    half = 0.5 * (b - a)
    mid = 0.5 * (a + b)
    x = (mid[:, None] + half[:, None] * xi[None, :]).ravel()
    w = (half[:, None] * wi[None, :]).ravel()
    return x, w


def bat_quadrature(
    bat: Bat, lo: float = 0.0, hi: float | None = None, max_step: float = 0.005
) -> tuple[np.ndarray, np.ndarray]:
    """Quadrature (points, weights in m) over [lo, hi] that respects the bat's breakpoints."""
    hi = bat.length_m if hi is None else hi
    bp = bat.breakpoints()
    edges = np.unique(np.concatenate([[lo, hi], bp[(bp > lo) & (bp < hi)]]))
    fine = [edges[:1]]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        n = max(1, int(np.ceil((b - a) / max_step)))
        fine.append(np.linspace(a, b, n + 1)[1:])
    return gauss_points(np.concatenate(fine))
