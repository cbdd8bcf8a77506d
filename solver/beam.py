"""Timoshenko beam FE of a variable-section bat: mesh, element matrices, assembly, modes.

Degrees of freedom per node: transverse displacement w (m) and section rotation
theta (rad), ordered [w0, th0, w1, th1, ...]. Two-node elements use the exact
("interdependent") Timoshenko stiffness and the matching consistent mass
(Friedman & Kosmatka 1993), with element properties from Gauss quadrature of the
section over the element (flexibilities averaged for EI and kGA, masses for rhoA, rhoI).
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Any

import numpy as np
import scipy.linalg

from .bat import Bat
from .blas import single_threaded
from .section import gauss_points_between, section


@dataclass(frozen=True)
class BeamModel:
    """Assembled beam: node positions (m), element properties and matrices; the global K
    (N/m, ...) and M (kg, ...) and their lower bands, each summed when first asked for."""

    x: np.ndarray  # (n_nodes,)
    EI: np.ndarray  # noqa: N815 - (n_elements,) N m^2
    kGA: np.ndarray  # noqa: N815 - (n_elements,) N
    k_el: np.ndarray  # (n_elements, 4, 4) element stiffnesses, element e's at DOF 2e
    m_el: np.ndarray  # (n_elements, 4, 4) element masses
    point_masses: tuple[tuple[int, float], ...] = ()  # (node, kg) lumped on w

    # Summed when first read and kept (cached_property writes the instance's __dict__,
    # which a frozen dataclass allows).
    @cached_property
    def K(self) -> np.ndarray:  # noqa: N802
        """(2n, 2n) global stiffness, read-only."""
        return _read_only(_summed(len(self.x), self.k_el))

    @cached_property
    def M(self) -> np.ndarray:  # noqa: N802
        """(2n, 2n) global mass with the point masses, read-only."""
        return _read_only(self._with_masses(_summed(len(self.x), self.m_el), 2))

    @cached_property
    def k_band(self) -> np.ndarray:
        """(2n, 4) K's lower band, band[j, d] = K[j + d, j], read-only (K's entries to the bit)."""
        return _read_only(_banded(len(self.x), self.k_el))

    @cached_property
    def m_band(self) -> np.ndarray:
        """(2n, 4) M's lower band, read-only (M's entries to the bit)."""
        return _read_only(self._with_masses(_banded(len(self.x), self.m_el), 1))

    def add_to(self, k: np.ndarray, m: np.ndarray) -> None:
        """Sum K and M (N/m ..., kg ...) into the leading (2n, 2n) blocks of k and m, zeros
        there: their entries as K and M have them, without K and M being made."""
        n = len(self.x)
        for name, a in (("k", k), ("m", m)):
            if a.ndim != 2 or min(a.shape) < 2 * n:
                raise ValueError(f"add_to: {name} of shape {a.shape} is smaller than the "
                                 f"model's (2n, 2n) = {(2 * n, 2 * n)}")
        _summed(n, self.k_el, k[: 2 * n, : 2 * n])
        self._with_masses(_summed(n, self.m_el, m[: 2 * n, : 2 * n]), 2)

    def read_only(self) -> BeamModel:
        """This model with its element arrays made read-only (a model that is kept)."""
        for arr in (self.x, self.EI, self.kGA, self.k_el, self.m_el):
            arr.setflags(write=False)
        return self

    def _with_masses(self, a: np.ndarray, dims: int) -> np.ndarray:
        """a (M, or its band: dims 2 or 1 index its diagonal) with the point masses added on
        w, after the elements' sum (as an element loop followed by them would)."""
        for i, mass in self.point_masses:
            a[(2 * i, 2 * i) if dims == 2 else (2 * i, 0)] += mass
        return a


def _read_only(arr: np.ndarray) -> np.ndarray:
    """arr, no longer writable."""
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Modes:
    """Natural frequencies (Hz) and mass-normalised mode shapes (columns over all DOFs)."""

    freq_hz: np.ndarray
    shapes: np.ndarray
    dofs: np.ndarray  # indices of the free DOFs the shapes were solved on


def element_stiffness(length: float, ei: float, kga: float) -> np.ndarray:
    """4x4 Timoshenko element stiffness (exact shape functions), DOFs (w1, th1, w2, th2)."""
    return element_stiffnesses(np.array([length]), np.array([ei]), np.array([kga]))[0]


# The 4x4 element matrices are symmetric, with entries that are a few values and their
# negatives: built as one gather of those values by these patterns (index into the stacked
# values, then negatives), which makes each entry by the same arithmetic as writing it out.
_STIFFNESS_PATTERN = np.array([[0, 1, 4, 1], [1, 2, 5, 3], [4, 5, 0, 5], [1, 3, 5, 2]])
_MASS_PATTERN = np.array([[0, 1, 2, 3], [1, 4, 5, 6], [2, 5, 0, 7], [3, 6, 7, 4]])


# Up to this many elements (a location's one or two) the element matrices are made on floats,
# element by element, by the same operations: no array calls for each value.
SCALAR_ELEMENTS = 4
# Up to this many nodes' band rows (a location's edit: the two or three nodes of its one or
# two fresh elements) are summed on floats (_band_rows), the same sums.
SCALAR_NODES = 4


def element_stiffnesses(length: np.ndarray, ei: np.ndarray, kga: np.ndarray) -> np.ndarray:
    """(ne, 4, 4) element_stiffness of every element at once (N/m, N, N m)."""
    cube = length**3  # numpy's power (not a product of three): both paths use it
    return _per_element(_stiffness_values, _STIFFNESS_PATTERN, length, cube, ei, kga)


def _per_element(values: Callable[..., list[Any]], pattern: np.ndarray,
                 *columns: np.ndarray) -> np.ndarray:
    """(ne, 4, 4) matrices from values(*columns)' distinct entries (a list of floats, or of
    arrays) placed by pattern: on floats element by element for a location's few elements,
    else on whole arrays (also for none: an empty (0, 4, 4))."""
    if 0 < len(columns[0]) <= SCALAR_ELEMENTS:
        rows = [values(*e) for e in zip(*(c.tolist() for c in columns), strict=True)]
        return np.array(rows)[:, pattern]
    return np.stack(values(*columns), axis=-1)[:, pattern]


def _stiffness_values(L, cube, ei, kga):  # noqa: N803, ANN001, ANN202 - floats or arrays alike
    """element_stiffnesses' six distinct entries, of floats or of arrays (cube: L**3)."""
    phi = 12.0 * ei / (kga * (L * L))
    c = ei / (cube * (1.0 + phi))
    v12, v6 = c * 12.0, c * (6 * L)
    return [v12, v6, c * ((4 + phi) * L * L), c * ((2 - phi) * L * L), -v12, -v6]


def element_mass(length: float, rho_a: float, rho_i: float, phi: float) -> np.ndarray:
    """4x4 consistent Timoshenko element mass: translational (rhoA) plus rotary (rhoI)."""
    return element_masses(np.array([length]), np.array([rho_a]), np.array([rho_i]),
                          np.array([phi]))[0]


def element_masses(length: np.ndarray, rho_a: np.ndarray, rho_i: np.ndarray,
                   phi: np.ndarray) -> np.ndarray:
    """(ne, 4, 4) element_mass of every element at once (kg, kg m, kg m^2): the
    translational (rhoA) matrix plus the rotary (rhoI) one, entry by entry."""
    return _per_element(_mass_values, _MASS_PATTERN, length, rho_a, rho_i, phi)


def _mass_values(L, rho_a, rho_i, p):  # noqa: N803, ANN001, ANN202 - floats or arrays alike
    """element_masses' eight distinct entries, of floats or of arrays (the same operations:
    squares as products, which is what numpy's x ** 2 is)."""
    p2 = p * p
    q2 = (1 + p) * (1 + p)
    mt = rho_a * L / (210.0 * q2)
    t11 = 70 * p2 + 147 * p + 78
    t12 = (35 * p2 + 77 * p + 44) * L / 4
    t13 = 35 * p2 + 63 * p + 27
    t14 = -(35 * p2 + 63 * p + 26) * L / 4
    t22 = (7 * p2 + 14 * p + 8) * L * L / 4
    t24 = -(7 * p2 + 14 * p + 6) * L * L / 4
    mr = rho_i / (30.0 * q2 * L)
    r12 = (3 - 15 * p) * L
    r22 = (10 * p2 + 5 * p + 4) * L * L
    r24 = (5 * p2 - 5 * p - 1) * L * L
    # Trans rows [t11 t12 t13 t14] [t12 t22 -t14 t24] [t13 -t14 t11 -t12] [t14 t24 -t12 t22],
    # rot rows [36 r12 -36 r12] [r12 r22 -r12 r24] [-36 -r12 36 -r12] [r12 r24 -r12 r22]:
    # the sums' distinct values, and (1,2) = -(0,3), (2,3) = -(0,1).
    d03 = mt * t14 + mr * r12
    d01 = mt * t12 + mr * r12
    return [mt * t11 + mr * 36.0, d01, mt * t13 + mr * -36.0, d03,
            mt * t22 + mr * r22, -d03, mt * t24 + mr * r24, -d01]


# An extra point (an impact location) this close (m) to a node every mesh has (an end, the
# pivot, a point mass) is moved onto that node. Between the two, an element of length l
# would raise the pencil's largest eigenvalue as 1/l^2 (shear: ~kGA / (rhoA l^2)), and with
# it the eigen-solvers' error, eps lambda_max: over the catalogue's bats, the lowest modes
# moved by up to 4e-5 (relative) at l = 11 um, 4e-3 at 1 um, to 0 Hz at 0.1 um. The move
# shifts the contact by at most this much: the modes' value there changes by ~1e-4 at the
# barrel's end (relative; up to 9e-4 by the knob, where it is small). 10 um keeps both near
# 1e-4 and lies far inside any grid spacing the mesh is used with (0.3 h: 2.7 mm at 96).
SNAP_M = 1e-5


def node_positions(bat: Bat, n_elements: int = 96, extra: tuple[float, ...] = ()) -> np.ndarray:
    """Nodes (m): a uniform grid over the bat plus the pivot, point masses and extra points
    (an extra point within SNAP_M of the ends, the pivot or a point mass taken as it)."""
    fixed = _fixed_nodes(bat)
    extra = tuple(_snapped(p, fixed) for p in extra)
    _, must, keep = _grid_and_must(bat, n_elements, extra)
    return np.unique(np.concatenate([keep, must, [0.0, bat.length_m]]))


def _fixed_nodes(bat: Bat) -> tuple[float, ...]:
    """The points (m) every mesh of the bat has as nodes: its ends, pivot and point masses."""
    return (0.0, bat.length_m, bat.pivot_m, *(p.x_m for p in bat.point_masses))


def _snapped(point: float, fixed: tuple[float, ...]) -> float:
    """point (m), or the first of the fixed nodes within SNAP_M of it (see SNAP_M)."""
    for f in fixed:
        if abs(point - f) <= SNAP_M:
            return f
    return point


def _grid_and_must(bat: Bat, n_elements: int,
                   extra: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """node_positions' uniform grid, the points that must be nodes, and the grid points kept."""
    grid = np.linspace(0.0, bat.length_m, n_elements + 1)
    must = np.array([bat.pivot_m, *(p.x_m for p in bat.point_masses), *extra])
    keep = grid[np.min(np.abs(grid[:, None] - must[None, :]), axis=1) > 0.3 * grid[1]]
    return grid, must, keep


def element_properties(bat: Bat, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, ...]:
    """EI (N m^2), kGA (N) and the (ne, 4, 4) stiffness and mass of the elements (a[i], b[i]).

    Each element's values come from its own Gauss points alone: the same element in two
    meshes gets the same values, to the bit.
    """
    ne = len(a)
    lengths = b - a
    gx, gw = gauss_points_between(a, b, order=4)
    sec = section(bat, gx)
    w = gw.reshape(ne, 4)
    total = np.add.reduce  # np.sum's own reduction, without its wrapper (a location's few)
    ei = lengths / total(w / sec.EI.reshape(ne, 4), axis=1)
    kga = lengths / total(w / sec.kGA.reshape(ne, 4), axis=1)
    rho_a = total(w * sec.rhoA.reshape(ne, 4), axis=1) / lengths
    rho_i = total(w * sec.rhoI.reshape(ne, 4), axis=1) / lengths
    phi = 12.0 * ei / (kga * lengths**2)
    return (ei, kga, element_stiffnesses(lengths, ei, kga),
            element_masses(lengths, rho_a, rho_i, phi))


def assemble(bat: Bat, x_nodes: np.ndarray) -> BeamModel:
    """The bat's beam on nodes x (m), with its point masses: element properties and
    matrices now, the global K and M (and bands) when asked for (location_beam: a
    location's mesh edited from the uniform one)."""
    ei, kga, k_el, m_el = element_properties(bat, x_nodes[:-1], x_nodes[1:])
    masses = tuple((int(np.argmin(np.abs(x_nodes - p.x_m))), p.mass_kg)
                   for p in bat.point_masses)
    return BeamModel(x_nodes, ei, kga, k_el, m_el, masses)


def _summed(n: int, blocks: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """The (2n, 2n) sum of the (n - 1, 4, 4) element blocks (element e's at DOF 2e), made in
    out (zeros) if given."""
    # The strided views below are not bounds-checked: out and blocks must be these shapes.
    if blocks.shape != (max(n - 1, 0), 4, 4):
        raise ValueError(f"_summed: blocks of shape {blocks.shape} for {n} nodes: "
                         f"need {(max(n - 1, 0), 4, 4)}")
    out = np.zeros((2 * n, 2 * n)) if out is None else out
    if out.shape != (2 * n, 2 * n):
        raise ValueError(f"_summed: out of shape {out.shape}: need {(2 * n, 2 * n)}")
    s0, s1 = out.strides
    # A global entry gets at most two elements' terms, and a + b == b + a, so adding the
    # even elements' blocks, then the odd ones' (neither set overlapping itself: each is one
    # strided view of out, element e's block at [2e, 2e]), is the element loop's sum.
    for first in (0, 1):
        part = blocks[first::2]
        view = np.lib.stride_tricks.as_strided(out[2 * first:, 2 * first:],
                                               shape=(len(part), 4, 4),
                                               strides=(4 * (s0 + s1), s0, s1))
        view += part
    return out


def _banded(n: int, blocks: np.ndarray) -> np.ndarray:
    """(2n, 4) lower band of _summed(n, blocks): the same two terms per entry, to the bit."""
    return _band_rows(blocks, 0, n - 1)


def _band_rows(blocks: np.ndarray, first: int, last: int) -> np.ndarray:
    """The rows of nodes first..last (2 each) of _banded(len(blocks) + 1, blocks).

    Node k's rows (w, theta), band[2k + s, d] = K[2k + s + d, 2k + s], hold element k's
    entries (r, c) = (s + d, s) and element k - 1's (2 + s + d, 2 + s): at most two terms,
    added to 0 in either order (a + b == b + a), as _summed adds them.
    """
    ne = len(blocks)
    if last - first + 1 <= SCALAR_NODES:  # a location's few nodes: the same sums on floats
        return _few_band_rows(blocks, first, last)
    out = np.zeros((last - first + 1, 2, 4))
    right = blocks[first:min(last + 1, ne)]  # element k of node k, while there is one
    out[: len(right), 0, :] += right[:, :, 0]
    out[: len(right), 1, :3] += right[:, 1:, 1]
    skip = 1 if first == 0 else 0  # node 0 has no element on its left
    left = blocks[first - 1 + skip:last]
    out[skip:, 0, :2] += left[:, 2:, 2]
    out[skip:, 1, 0] += left[:, 3, 3]
    return out.reshape(-1, 4)


def _few_band_rows(blocks: np.ndarray, first: int, last: int) -> np.ndarray:
    """_band_rows on floats: 0 + element k's term, + element k - 1's, entry by entry."""
    lo = max(first - 1, 0)
    near = blocks[lo:last + 1].tolist()  # [element][r][c]
    rows = []
    for k in range(first, last + 1):
        w, theta = [0.0] * 4, [0.0] * 4
        if k < len(blocks):
            right = near[k - lo]
            w = [0.0 + right[d][0] for d in range(4)]
            theta = [0.0 + right[1 + d][1] for d in range(3)] + [0.0]
        if k >= 1:
            left = near[k - 1 - lo]
            w[0] += left[2][2]
            w[1] += left[3][2]
            theta[0] += left[3][3]
        rows += [w, theta]
    return np.array(rows)


# Bats whose uniform mesh is kept: as many as batmodal keeps models of (its CACHE_SIZE), so
# that a worker cycling through more bats than this cache holds does not assemble the
# whole mesh again at each new location (~50 kB an entry while nothing reads its K or M).
UNIFORM_BATS = 32


@lru_cache(maxsize=UNIFORM_BATS)
def uniform_beam(bat: Bat, n_elements: int) -> BeamModel:
    """assemble's model on node_positions(bat, n_elements), read-only, kept per bat: the
    base that each impact location's mesh is assembled from (bat_modal)."""
    return assemble(bat, node_positions(bat, n_elements)).read_only()


def _node_at(xs: list[float], x: np.ndarray, point: float) -> int:
    """assemble's node of a point mass, argmin |x - point|: the point itself, a node."""
    k = bisect_left(xs, point)
    return k if k < len(xs) and xs[k] == point else int(np.argmin(np.abs(x - point)))


@lru_cache(maxsize=UNIFORM_BATS)
def _uniform_edit(bat: Bat, n_elements: int) -> tuple[BeamModel, list[float], list[bool], float,
                                                      tuple[float, ...]]:
    """uniform_beam, its nodes (m, a list), which of them are grid points alone (an extra
    point within the threshold drops them; the pivot, point masses and ends stay), that
    threshold (m) and the nodes an extra point is moved onto (_snapped): node_positions' own
    values, made once per bat (one look-up a location)."""
    grid, _, keep = _grid_and_must(bat, n_elements, ())
    base = uniform_beam(bat, n_elements)
    fixed = _fixed_nodes(bat)  # the must points without extras, and the ends
    removable = np.isin(base.x, keep) & ~np.isin(base.x, fixed)
    return base, base.x.tolist(), removable.tolist(), float(0.3 * grid[1]), fixed


def location_beam(bat: Bat, n_elements: int, location_m: float) -> BeamModel:
    """The beam on node_positions(bat, n_elements, extra=(location_m,)) (m), bands made:
    assemble's model from uniform_beam to the bit, by editing the uniform one.

    The location's node replaces the grid point near it: only the elements around it are
    integrated, only their nodes' rows of the bands are summed again (as _banded sums them:
    two terms an entry, a + b == b + a), the rest is the uniform model's, copied.
    """
    base, nodes, removable, threshold, fixed = _uniform_edit(bat, n_elements)
    loc = _snapped(float(location_m), fixed)
    pos = bisect_left(nodes, loc)
    # node_positions drops a grid point unless its distance to every must point (here only
    # the location is new) exceeds the threshold: the same test on the same floats.
    near = range(bisect_left(nodes, loc - 2.0 * threshold),
                 bisect_right(nodes, loc + 2.0 * threshold))
    drop = [k for k in near if removable[k] and not abs(nodes[k] - loc) > threshold]
    start = min([pos, *drop])
    stop = max([pos + (pos < len(nodes) and nodes[pos] == loc), *(k + 1 for k in drop)])
    mid = sorted({*(nodes[k] for k in range(start, stop) if k not in drop), loc})
    if mid == nodes[start:stop]:  # the location is a node already
        return _sharing(base)
    xs = nodes[:start] + mid + nodes[stop:]
    x = np.array(xs)
    shift = len(x) - len(nodes)
    # Each new element is an old one (j: its index there) or fresh (integrated again).
    j = np.arange(len(x) - 1)
    j[start:] -= shift
    fresh = []
    for c in range(max(start - 1, 0), min(start + len(mid) - 1, len(x) - 2) + 1):
        k = bisect_left(nodes, xs[c])
        if k + 1 < len(nodes) and nodes[k] == xs[c] and nodes[k + 1] == xs[c + 1]:
            j[c] = k
        else:
            j[c] = 0  # a placeholder: integrated below
            fresh.append(c)
    ei, kga, k_el, m_el = (base.EI[j], base.kGA[j], base.k_el[j], base.m_el[j])
    where = np.array(fresh)
    for whole, part in zip((ei, kga, k_el, m_el),
                           element_properties(bat, x[:-1][where], x[1:][where]), strict=True):
        whole[where] = part
    masses = tuple((_node_at(xs, x, p.x_m), p.mass_kg) for p in bat.point_masses)
    model = BeamModel(x, ei, kga, k_el, m_el, masses)
    # The fresh elements' nodes first..last get their rows summed again; the nodes before
    # keep their index, those after move by shift.
    first, last = fresh[0], fresh[-1] + 1
    for name, blocks, old in (("k_band", k_el, base.k_band), ("m_band", m_el, base.m_band)):
        local = _band_rows(blocks, first, last)
        if name == "m_band":
            for i, mass in masses:
                if first <= i <= last:
                    local[2 * (i - first), 0] += mass
        model.__dict__[name] = _read_only(np.concatenate(
            [old[: 2 * first], local, old[2 * (last + 1 - shift):]]))
    return model


def _sharing(model: BeamModel) -> BeamModel:
    """A model of its own over model's arrays (read-only: shared) and bands, so that what is
    kept on it later (K, M: ~0.6 MB) is not kept on model (a cached one) too."""
    model.k_band, model.m_band  # noqa: B018 - made on model (its edits read them too)
    copy = BeamModel(model.x, model.EI, model.kGA, model.k_el, model.m_el, model.point_masses)
    copy.__dict__.update(model.__dict__)  # its fields and what it has made: the same arrays
    return copy


@single_threaded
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
