"""A swinging bat, seen from an impact point, as mass-normalised modes (a ModalTarget).

The Timoshenko beam of the bat is pinned at the pivot (rotation free), or held there by the
grips' spring (solver/grip.py: the pivot's w DOF then stays free, with the spring to the
arm; the grip's dashpot couples the modes and is solved in batresponse). For hollow bats
the barrel adds the trampoline: by default its Flügge shell modes (solver/shell.py), each a
relative coordinate h_j of the wall against the beam (w at the mode's antinode), so that
the ball's patch moves by w_beam + sum psi_j h_j; with barrel_model = "ring" the single
ring mode of solver/hoop.py hangs between the ball and the beam as a spring-mass and the
ball touches the hoop mass. The initial velocity is the rigid rotation omega (x - x_pivot),
which is exactly the rigid mode.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np

from .bandeig import band_eigenpairs, band_product, lower_band
from .bat import Bat
from .beam import BeamModel, location_beam
from .blas import single_threaded
from .errors import ModelError
from .grip import Grip
from .hoop import HoopMode, Ring, barrel_ring, ring_at
from .shell import BarrelShell, Cylinder, barrel_cylinder, barrel_span, shell_modes
from .target import ModalTarget

SWING_POINT_FROM_END_M = 0.150  # swing speed is measured 6 in from the barrel end
# Modal models kept per process, keyed by the frozen bat and the location: a session's shots
# and a study's worker revisit the same points (each model ~0.3-0.4 MB with its response
# maps; K and M over all DOFs, ~0.6 MB more, only if asked for).
CACHE_SIZE = 32
# The ring hoop's DOF sits between w and theta of the contact node: the beam's couplings
# across it (half-bandwidth 3) reach one diagonal further. lower_band gathers no diagonal
# past this one (a test holds every catalogue bat's ring pencil to it).
HOOP_BANDWIDTH = 4


@dataclass(frozen=True)
class BatModal:
    """The bat's modal model for one impact location, and what is needed to post-process."""

    bat: Bat
    location_m: float
    beam: BeamModel
    free: np.ndarray  # indices of free DOFs of the (beam + hoop) system
    shapes: np.ndarray  # (n_free, n_modes), mass-normalised
    omega: np.ndarray  # (n_modes,) rad/s, 0 for the rigid rotation
    contact_dof: int  # index into free DOFs where the ball pushes
    pivot_dof: int  # global DOF index of w at the pivot (pinned, or on the grip's spring)
    impact_node: int
    hoop: HoopMode | None
    moi_kgm2: float  # the model's MOI about the pivot (rigid mode's generalised inertia)
    n_elements: int = 96  # the beam mesh's nominal element count (bat_modal's argument)
    shell: BarrelShell | None = None  # the barrel's shell modes (barrel_model = "shell")
    # Contact weights over the free DOFs (the shell's w_beam + sum psi_j h_j); None: the
    # contact is the one DOF contact_dof.
    contact_weights: np.ndarray | None = None
    n_modes: int = 60  # bat_modal's argument (the shell adds its modes to these)
    grip: Grip | None = None  # None: the rigid pin
    # (K, M) over all DOFs where the model was solved on them (the ring hoop's); None: they
    # are the beam's, the shell's diagonal and the grip's spring, made when asked for.
    full: tuple[np.ndarray, np.ndarray] | None = None
    # What is derived from the model once and kept with it (batresponse's response maps):
    # the model is read-only, so what is made from it stays valid as long as it lives.
    derived: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def K_full(self) -> np.ndarray:  # noqa: N802
        """Beam (+ shell or hoop, + grip) stiffness over all DOFs, read-only."""
        return self._full()[0]

    @property
    def M_full(self) -> np.ndarray:  # noqa: N802
        """Beam (+ shell or hoop) mass over all DOFs, read-only."""
        return self._full()[1]

    @property
    def n_dofs(self) -> int:
        """Number of DOFs of the whole system (beam, shell or hoop), the pinned one included."""
        extra = 1 if self.hoop is not None else 0 if self.shell is None else len(self.shell.modes)
        return 2 * len(self.beam.x) + extra

    def _full(self) -> tuple[np.ndarray, np.ndarray]:
        """(K, M) over all DOFs: the model's own, or made from its parts."""
        return self.full if self.full is not None else self._assembled

    @cached_property
    def _assembled(self) -> tuple[np.ndarray, np.ndarray]:
        """(K, M) over all DOFs from the beam's, the shell's diagonal and the grip's spring,
        made when first read and kept (read-only)."""
        k, m = self.beam.K, self.beam.M
        if self.shell is not None:
            k, m = _with_shell(k, m, self.shell)
        if self.grip is not None:
            k = k.copy()
            k[self.pivot_dof, self.pivot_dof] += self.grip.stiffness_N_m
        for arr in (k, m):
            arr.setflags(write=False)
        return k, m

    @property
    def contact_phi(self) -> np.ndarray:
        """(n_modes,) each mode's displacement at the contact (1/sqrt(kg))."""
        if self.contact_weights is None:
            return self.shapes[self.contact_dof]
        return self.contact_weights @ self.shapes

    @property
    def hoop_freq_hz(self) -> float | None:
        """The barrel's (2,1) frequency (Hz) by the model in use; None when off the barrel."""
        if self.hoop is not None:
            return self.hoop.freq_hz
        if self.shell is not None and self.shell.modes:
            return self.shell.freq21_hz
        return None
    @property
    def pivot_shape(self) -> np.ndarray:
        """(n_modes,) each mode's displacement at the pivot (0 for the rigid pin)."""
        if self.grip is None:
            return np.zeros(len(self.omega))
        return self.shapes[int(np.searchsorted(self.free, self.pivot_dof))]

    def target(self, omega_rad_s: float) -> ModalTarget:
        """The ModalTarget of this bat swinging at omega_rad_s about the pivot."""
        qd0 = np.zeros(len(self.omega))
        qd0[0] = omega_rad_s * np.sqrt(self.moi_kgm2)
        return ModalTarget(
            omega_rad_s=self.omega,
            phi=self.contact_phi,
            q0=np.zeros(len(self.omega)),
            qd0=qd0,
            rigid=np.arange(len(self.omega)) == 0,
            zeta=self.zeta,
        )

    @property
    def zeta(self) -> np.ndarray:
        """(n_modes,) modal damping ratios: each shell mode's, weighted by its share of the
        mode's kinetic energy (a mode is the beam's or one shell mode's: 0 or 1)."""
        out = np.zeros(len(self.omega))
        if self.shell is not None and self.shell.modes:
            nbeam = 2 * len(self.beam.x)
            rows = np.searchsorted(self.free, nbeam + np.arange(len(self.shell.modes)))
            mass = _shell_diagonals(self.shell)[1]
            share = mass[:, None] * self.shapes[rows] ** 2
            out = np.array([md.zeta for md in self.shell.modes]) @ share
            out[0] = 0.0
        return out

    def omega_of(self, qd: np.ndarray) -> float:
        """Rigid angular velocity (rad/s) of a modal velocity state."""
        return float(qd[0] / np.sqrt(self.moi_kgm2))


def swing_omega(bat: Bat, swing_speed_m_s: float) -> float:
    """Angular velocity (rad/s) that gives the swing speed 150 mm from the barrel end."""
    return swing_speed_m_s / (bat.length_m - SWING_POINT_FROM_END_M - bat.pivot_m)


@single_threaded
def bat_modal(bat: Bat, location_m: float, n_modes: int = 60, n_elements: int = 96,
              grip: Grip | None = None) -> BatModal:
    """Pinned (or gripped) beam (+ hoop) modes of a bat for an impact at location_m (m).

    The model is built once per (bat, location, n_modes, n_elements, grip) in a process and
    then shared: its arrays are read-only. A location off the bat (not 0 to its length) is
    refused with a ModelError.
    """
    loc = float(location_m)
    if not 0.0 <= loc <= bat.length_m:  # NaN too
        raise ModelError(f"impact location {loc * 1e3!r} mm is off the bat '{bat.name}': "
                         f"use 0 to {bat.length_m * 1e3:g} mm from the knob")
    return _bat_modal(bat, loc, int(n_modes), int(n_elements), grip)


@lru_cache(maxsize=CACHE_SIZE)
def _bat_modal(bat: Bat, location_m: float, n_modes: int, n_elements: int,
               grip: Grip | None = None) -> BatModal:
    """bat_modal's model, built (the cache's miss path)."""
    beam = location_beam(bat, n_elements, location_m)
    x = beam.x
    ndof = 2 * len(x)
    node = int(np.argmin(np.abs(x - location_m)))
    pivot_dof = 2 * int(np.argmin(np.abs(x - bat.pivot_m)))
    if bat.hollow and bat.barrel_model == "ring":
        hoop = ring_at(location_m, _ring(bat))
        if hoop is not None:  # None: off the barrel, the beam alone
            return _with_hoop(bat, location_m, beam, hoop, node, pivot_dof, n_modes,
                              n_elements, grip)
    shell = barrel_shell(bat, location_m) if bat.hollow and bat.barrel_model == "shell" else None
    n_shell = 0 if shell is None else len(shell.modes)
    # Solved on the beam's bands; the shell's DOFs (after the beam's) are coupled to nothing
    # in K and M, each its own eigenpair (solved apart). K and M over all DOFs are made
    # only if asked for (BatModal.K_full).
    beam_free = _free_dofs(ndof, pivot_dof, grip)
    if grip is not None:
        kband, mband = beam.k_band.copy(), beam.m_band.copy()
        kband[pivot_dof, 0] += grip.stiffness_N_m
    else:
        kband, mband = _pinned(beam.k_band, pivot_dof), _pinned(beam.m_band, pivot_dof)
    free = np.concatenate([beam_free, ndof + np.arange(n_shell)])
    # The shell's relative coordinates stay 0 in the rigid rotation.
    rigid_beam = _rigid_rotation(x, bat.pivot_m)
    moi = float(band_product(beam.m_band, rigid_beam[np.newaxis])[0] @ rigid_beam)
    rigid = np.concatenate([rigid_beam[beam_free], np.zeros(n_shell)])
    count = min(n_modes + n_shell, len(free))
    apart_k, apart_m = (None, None) if shell is None else _shell_diagonals(shell)
    vals, vecs = band_eigenpairs(kband, mband, count, apart_k, apart_m)
    contact = int(np.searchsorted(free, 2 * node))
    weights = None
    if shell is not None:
        weights = np.zeros(len(free))
        weights[contact] = 1.0
        weights[len(beam_free):] = [md.participation for md in shell.modes]
    return _finished(BatModal(bat, location_m, beam, free, vecs, _omega(vals), contact,
                              pivot_dof, node, None, moi, n_elements, shell=shell,
                              contact_weights=weights, n_modes=n_modes, grip=grip), rigid)


def _free_dofs(n: int, pivot_dof: int, grip: Grip | None) -> np.ndarray:
    """The model's free DOFs of n: all but the pinned pivot's w, or all of them on grips."""
    if grip is not None:
        return np.arange(n)
    return np.concatenate([np.arange(pivot_dof), np.arange(pivot_dof + 1, n)])


def _pinned(band: np.ndarray, dof: int) -> np.ndarray:
    """The lower band (n - 1, kd + 1) of the symmetric matrix of band (n, kd + 1) with its
    row and column dof left out (bandeig.sub_band's entries, copied): the rows above dof
    that reach past it take the next diagonal from there on."""
    kd = band.shape[1] - 1
    top = max(dof - kd, 0)
    out = np.empty((band.shape[0] - 1, kd + 1))
    out[:top] = band[:top]
    out[dof:] = band[dof + 1:]
    for j in range(top, dof):
        keep = dof - j  # diagonals d < keep stay; d >= keep skip the dropped DOF
        out[j, :keep] = band[j, :keep]
        out[j, keep:kd] = band[j, keep + 1:]
        out[j, kd] = 0.0
    return out


def _rigid_rotation(x: np.ndarray, pivot_m: float) -> np.ndarray:
    """(2n,) the beam's exact rigid rotation about the pivot: w = x - x_p, theta = 1."""
    out = np.empty(2 * len(x))
    out[0::2] = x - pivot_m
    out[1::2] = 1.0
    return out


def _omega(vals: np.ndarray) -> np.ndarray:
    """The modes' circular frequencies (rad/s) from their eigenvalues, the rigid one 0."""
    omega = np.sqrt(np.clip(vals, 0.0, None))
    omega[0] = 0.0
    return omega


def _finished(modal: BatModal, rigid: np.ndarray) -> BatModal:
    """modal with its rigid mode made exact (rigid over the free DOFs, M-normalised) and
    its arrays read-only."""
    modal.shapes[:, 0] = rigid / np.sqrt(modal.moi_kgm2)
    modal.beam.read_only()
    for arr in (modal.free, modal.shapes, modal.omega,
                *(() if modal.contact_weights is None else (modal.contact_weights,)),
                *(() if modal.full is None else modal.full)):
        arr.setflags(write=False)
    return modal


def _with_hoop(bat: Bat, location_m: float, beam: BeamModel, hoop: HoopMode, node: int,
               pivot_dof: int, n_modes: int, n_elements: int, grip: Grip | None) -> BatModal:
    """bat_modal's model of a hollow bat with the ring hoop (barrel_model = "ring")."""
    ndof = 2 * len(beam.x)
    k_full = np.zeros((ndof + 1, ndof + 1))
    m_full = np.zeros((ndof + 1, ndof + 1))
    beam.add_to(k_full, m_full)
    # The ovalisation moves no centre of mass: the ring's mass stays in the beam, and
    # the hoop's kinetic energy is that of the relative motion h = w_contact - w_beam,
    # 1/2 m (h')^2. In (w_beam, w_contact) that is the block m [[1, -1], [-1, 1]], so
    # the bat's mass and MOI are unchanged by the hoop.
    b, c = 2 * node, ndof
    for (i, j), sign in (((b, b), 1.0), ((c, c), 1.0), ((b, c), -1.0), ((c, b), -1.0)):
        m_full[i, j] += sign * hoop.mass_kg
        k_full[i, j] += sign * hoop.stiffness_N_m
    if grip is not None:
        k_full[pivot_dof, pivot_dof] += grip.stiffness_N_m
    free = _free_dofs(ndof + 1, pivot_dof, grip)
    # The hoop moves with the beam in the rigid rotation.
    rigid_full = np.append(_rigid_rotation(beam.x, bat.pivot_m), beam.x[node] - bat.pivot_m)
    # The pinned DOF's entry of the rigid shape is 0 (the pivot is a node): M's full matrix
    # gives the free block's product without the block being formed.
    moi = float(rigid_full @ m_full @ rigid_full)
    count = min(n_modes, len(free))
    vals, vecs = _hoop_modes(k_full, m_full, count, free, 2 * node)
    return _finished(BatModal(bat, location_m, beam, free, vecs, _omega(vals),
                              int(np.searchsorted(free, ndof)), pivot_dof, node, hoop, moi,
                              n_elements, n_modes=n_modes, grip=grip, full=(k_full, m_full)),
                     rigid_full[free])


def _hoop_modes(k_full: np.ndarray, m_full: np.ndarray, count: int, free: np.ndarray,
                contact_w: int) -> tuple[np.ndarray, np.ndarray]:
    """The free DOFs' pencil's lowest `count` eigenvalues ((rad/s)^2) and M-normalised
    vectors (over free), solved on its band: the hoop's DOF (the last) is coupled only to w
    at the contact, so it is solved next to that DOF (half-bandwidth 4), not at the end (a
    full band)."""
    order, dofs = _hoop_order(free, contact_w)
    # bandeig.lowest_eigenpairs' bands of these DOFs, gathered at the width the hoop's
    # place gives them (band_eigenpairs drops a diagonal that is zero in both).
    vals, banded = band_eigenpairs(lower_band(k_full, HOOP_BANDWIDTH, dofs),
                                   lower_band(m_full, HOOP_BANDWIDTH, dofs), count)
    vecs = np.empty_like(banded)
    vecs[order] = banded
    return vals, vecs


def _hoop_order(free: np.ndarray, contact_w: int) -> tuple[np.ndarray, np.ndarray]:
    """The order the hoop's pencil is solved in (positions into free, the hoop's DOF, the
    last, moved to just after the contact's w) and those DOFs (int64)."""
    place = np.arange(len(free), dtype=float)
    place[-1] = np.searchsorted(free, contact_w) + 0.5
    order = np.argsort(place)
    return order, free[order].astype(np.int64)


def barrel_shell(bat: Bat, location_m: float) -> BarrelShell:
    """The barrel's shell modes for an impact at location_m (m from the knob) of a hollow bat."""
    span, cylinder = _barrel(bat)
    return shell_modes(location_m, span, cylinder, bat.contact_patch_m, bat.material.loss_factor)


@lru_cache(maxsize=CACHE_SIZE)
def _ring(bat: Bat) -> Ring:
    """The barrel's ring mode (solver/hoop.py) from the bat's tables: the bat's, whatever
    the impact location."""
    xs = np.linspace(0.0, bat.length_m, 861)
    return barrel_ring(xs, bat.diameter(xs), bat.wall(xs), bat.material.E1,
                       bat.material.density)


@lru_cache(maxsize=CACHE_SIZE)
def _barrel(bat: Bat) -> tuple[tuple[float, float], Cylinder]:
    """The barrel's span (m from the knob) and its uniform cylinder: the bat's, whatever the
    impact location."""
    span = barrel_span(np.asarray(bat.profile_x_m), np.asarray(bat.profile_d_m))
    xs = np.linspace(0.0, bat.length_m, 861)
    mat = bat.material
    return span, barrel_cylinder(*span, xs, bat.diameter(xs), bat.wall(xs), mat.E1,
                                 mat.density, mat.nu12)


def _shell_diagonals(shell: BarrelShell) -> tuple[np.ndarray, np.ndarray]:
    """The shell DOFs' K and M: M_j omega_j^2 and M_j (N/m, kg), one per mode."""
    mass = np.array([md.mass_kg for md in shell.modes])
    omega = 2.0 * np.pi * np.array([md.freq_hz for md in shell.modes])
    return mass * omega**2, mass


def _with_shell(k_beam: np.ndarray, m_beam: np.ndarray,
                shell: BarrelShell) -> tuple[np.ndarray, np.ndarray]:
    """Beam K, M with one DOF per shell mode appended, uncoupled: M_j and M_j omega_j^2.

    The shell coordinates h_j (w at the mode's antinode, relative to the beam) move no
    centre of mass (n >= 2), so the bat's mass and MOI stay the beam's, and the rigid
    rotation leaves them at 0.
    """
    nbeam, ns = k_beam.shape[0], len(shell.modes)
    stiffness, mass = _shell_diagonals(shell)
    k_full = np.zeros((nbeam + ns, nbeam + ns))
    m_full = np.zeros_like(k_full)
    k_full[:nbeam, :nbeam] = k_beam
    m_full[:nbeam, :nbeam] = m_beam
    k_full[nbeam:, nbeam:] = np.diag(stiffness)
    m_full[nbeam:, nbeam:] = np.diag(mass)
    return k_full, m_full
