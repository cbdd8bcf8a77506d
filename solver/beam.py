"""Timoshenko beam FE of a variable-section bat: mesh, element matrices, assembly, modes.

Degrees of freedom per node: transverse displacement w (m) and section rotation
theta (rad), ordered [w0, th0, w1, th1, ...]. Two-node elements use the exact
("interdependent") Timoshenko stiffness and the matching consistent mass
(Friedman & Kosmatka 1993), with element properties from Gauss quadrature of the
section over the element (flexibilities averaged for EI and kGA, masses for rhoA, rhoI).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .bat import Bat
from .section import gauss_points, section


@dataclass(frozen=True)
class BeamModel:
    """Assembled beam: node positions (m), global K (N/m, ...) and M (kg, ...) matrices."""

    x: np.ndarray  # (n_nodes,)
    K: np.ndarray  # noqa: N815 - (2n, 2n)
    M: np.ndarray  # noqa: N815 - (2n, 2n)
    EI: np.ndarray  # noqa: N815 - (n_elements,) N m^2
    kGA: np.ndarray  # noqa: N815 - (n_elements,) N


@dataclass(frozen=True)
class Modes:
    """Natural frequencies (Hz) and mass-normalised mode shapes (columns over all DOFs)."""

    freq_hz: np.ndarray
    shapes: np.ndarray
    dofs: np.ndarray  # indices of the free DOFs the shapes were solved on


def element_stiffness(length: float, ei: float, kga: float) -> np.ndarray:
    """4x4 Timoshenko element stiffness (exact shape functions), DOFs (w1, th1, w2, th2)."""
    return element_stiffnesses(np.array([length]), np.array([ei]), np.array([kga]))[0]


def element_stiffnesses(length: np.ndarray, ei: np.ndarray, kga: np.ndarray) -> np.ndarray:
    """(ne, 4, 4) element_stiffness of every element at once (N/m, N, N m)."""
    phi = 12.0 * ei / (kga * length**2)
    c = ei / (length**3 * (1.0 + phi))
    L = length  # noqa: N806
    one = np.ones_like(L)
    rows = [
        [12.0 * one, 6 * L, -12.0 * one, 6 * L],
        [6 * L, (4 + phi) * L * L, -6 * L, (2 - phi) * L * L],
        [-12.0 * one, -6 * L, 12.0 * one, -6 * L],
        [6 * L, (2 - phi) * L * L, -6 * L, (4 + phi) * L * L],
    ]
    return c[:, None, None] * np.moveaxis(np.array(rows), -1, 0)


def element_mass(length: float, rho_a: float, rho_i: float, phi: float) -> np.ndarray:
    """4x4 consistent Timoshenko element mass: translational (rhoA) plus rotary (rhoI)."""
    return element_masses(np.array([length]), np.array([rho_a]), np.array([rho_i]),
                          np.array([phi]))[0]


def element_masses(length: np.ndarray, rho_a: np.ndarray, rho_i: np.ndarray,
                   phi: np.ndarray) -> np.ndarray:
    """(ne, 4, 4) element_mass of every element at once (kg, kg m, kg m^2)."""
    L = length  # noqa: N806
    p, p2 = phi, phi * phi
    mt = rho_a * L / (210.0 * (1 + p) ** 2)
    t11 = 70 * p2 + 147 * p + 78
    t12 = (35 * p2 + 77 * p + 44) * L / 4
    t13 = 35 * p2 + 63 * p + 27
    t14 = -(35 * p2 + 63 * p + 26) * L / 4
    t22 = (7 * p2 + 14 * p + 8) * L * L / 4
    t24 = -(7 * p2 + 14 * p + 6) * L * L / 4
    trans = mt[:, None, None] * np.moveaxis(np.array(
        [[t11, t12, t13, t14], [t12, t22, -t14, t24], [t13, -t14, t11, -t12], [t14, t24, -t12, t22]]
    ), -1, 0)
    mr = rho_i / (30.0 * (1 + p) ** 2 * L)
    r12 = (3 - 15 * p) * L
    r22 = (10 * p2 + 5 * p + 4) * L * L
    r24 = (5 * p2 - 5 * p - 1) * L * L
    c36 = 36.0 * np.ones_like(L)
    rot = mr[:, None, None] * np.moveaxis(np.array(
        [[c36, r12, -c36, r12], [r12, r22, -r12, r24], [-c36, -r12, c36, -r12],
         [r12, r24, -r12, r22]]
    ), -1, 0)
    return trans + rot


def node_positions(bat: Bat, n_elements: int = 96, extra: tuple[float, ...] = ()) -> np.ndarray:
    """Nodes (m): a uniform grid over the bat plus the pivot, point masses and extra points."""
    grid = np.linspace(0.0, bat.length_m, n_elements + 1)
    must = np.array([bat.pivot_m, *(p.x_m for p in bat.point_masses), *extra])
    keep = grid[np.min(np.abs(grid[:, None] - must[None, :]), axis=1) > 0.3 * grid[1]]
    return np.unique(np.concatenate([keep, must, [0.0, bat.length_m]]))


def assemble(bat: Bat, x_nodes: np.ndarray) -> BeamModel:
    """Global stiffness and mass of the bat on nodes x (m), with its point masses."""
    n = len(x_nodes)
    k_glob = np.zeros((2 * n, 2 * n))
    m_glob = np.zeros((2 * n, 2 * n))
    lengths = np.diff(x_nodes)
    gx, gw = gauss_points(x_nodes, order=4)
    sec = section(bat, gx)
    ne = n - 1
    w = gw.reshape(ne, 4)
    ei = lengths / np.sum(w / sec.EI.reshape(ne, 4), axis=1)
    kga = lengths / np.sum(w / sec.kGA.reshape(ne, 4), axis=1)
    rho_a = np.sum(w * sec.rhoA.reshape(ne, 4), axis=1) / lengths
    rho_i = np.sum(w * sec.rhoI.reshape(ne, 4), axis=1) / lengths
    phi = 12.0 * ei / (kga * lengths**2)
    k_el = element_stiffnesses(lengths, ei, kga)
    m_el = element_masses(lengths, rho_a, rho_i, phi)
    # Element e's block starts at DOF 2e; a global entry gets at most two elements' terms,
    # and a + b == b + a, so adding the even elements' blocks, then the odd ones' (neither
    # set overlapping itself), is the element loop's sum.
    for first in (0, 1):
        rows = 2 * np.arange(first, ne, 2)[:, None, None] + np.arange(4)[None, :, None]
        cols = rows.transpose(0, 2, 1)
        k_glob[rows, cols] += k_el[first::2]
        m_glob[rows, cols] += m_el[first::2]
    for p in bat.point_masses:
        i = int(np.argmin(np.abs(x_nodes - p.x_m)))
        m_glob[2 * i, 2 * i] += p.mass_kg
    return BeamModel(x_nodes, k_glob, m_glob, ei, kga)


def modes(
    model: BeamModel, pinned_at: float | tuple[float, ...] | None = None, n_modes: int | None = None
) -> Modes:
    """Natural frequencies and mass-normalised shapes, free or pinned (w = 0) at given nodes."""
    dofs = np.arange(model.K.shape[0])
    if pinned_at is not None:
        where = np.atleast_1d(np.asarray(pinned_at, dtype=float))
        nodes = [int(np.argmin(np.abs(model.x - p))) for p in where]
        dofs = np.delete(dofs, [2 * i for i in nodes])
    k = model.K[np.ix_(dofs, dofs)]
    m = model.M[np.ix_(dofs, dofs)]
    hi = None if n_modes is None else min(n_modes, len(dofs)) - 1
    vals, vecs = scipy.linalg.eigh(k, m, subset_by_index=None if hi is None else (0, hi))
    omega = np.sqrt(np.clip(vals, 0.0, None))
    return Modes(omega / (2.0 * np.pi), vecs, dofs)


def bending_frequencies(
    model: BeamModel,
    pinned_at: float | tuple[float, ...] | None = None,
    count: int = 3,
    rigid_below_hz: float = 1.0,
) -> np.ndarray:
    """The first `count` non-rigid natural frequencies (Hz)."""
    f = modes(model, pinned_at, n_modes=count + 3).freq_hz
    return f[f > rigid_below_hz][:count]
