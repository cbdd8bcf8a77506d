"""What the bat feels during an impact: pivot reaction and bending stress, from F(t).

The bat is linear, so its response follows from the contact-force history alone: the
modal coordinates are re-integrated at the force samples, and the pivot reaction and
the bending moments are linear maps of those coordinates. With grips the grip's dashpot
couples the bending modes; the coupled system is solved in its complex modes (the
first-order form's eigenvectors), exactly for a force held constant over each sample
step. The ball's contact, solved before, saw the gripped modes without the dashpot (it
takes a few per cent of the vibration energy over the ~0.6 ms of contact, see
docs/physics.md); the barrel's shell modes keep their own modal damping (zeta) in both
paths. The response has its own energy ledger: the bat's energy at first contact plus the
ball's work equals its energy at the end of the window plus what the grip's dashpot and
the barrel's modal damping dissipated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.lib.stride_tricks import as_strided

from .bat import Bat
from .batmodal import CACHE_SIZE, BatModal
from .batresponse_kernels import complex_mode_history, pinned_response
from .beam import uniform_beam
from .errors import ModelError
from .section import Layer, Section, annulus, layers, section
from .target import ModalTarget


@dataclass(frozen=True)
class BatResponse:
    """Histories at the force samples t (s): pivot reaction (N), peak stress per node (Pa)."""

    t_s: np.ndarray
    pivot_reaction_N: np.ndarray  # noqa: N815 - transverse force the pivot exerts on the bat
    x_m: np.ndarray  # beam nodes (m from the knob)
    peak_stress_Pa: np.ndarray  # noqa: N815 - max over time of |sigma| in the outer fibre
    q_final: np.ndarray
    qd_final: np.ndarray
    # max over time of |sigma| at the core's outer fibre: the wood under a sleeve (the
    # same as peak_stress_Pa for a bat without one)
    peak_core_stress_Pa: np.ndarray  # noqa: N815
    energy: dict[str, float]  # the response's ledger (J), see response_ledger
    pivot_reaction_max_N: float  # noqa: N815 - max over time of |pivot_reaction_N|


def moment_matrix(modal: BatModal) -> np.ndarray:
    """(n_nodes, n_dof_beam) map from beam DOFs to the internal bending moment (N m) at nodes.

    An element's end moments from its stiffness; at inner nodes the two neighbours' values
    are averaged (they differ only by the element's inertia loading).
    """
    n = len(modal.beam.x)
    out = np.zeros((n, 2 * n))
    ke = modal.beam.k_el
    # Row e takes element e-1's right-end row, then minus element e's left-end row (the
    # moment on its left end, sign to internal moment): in that order, as an element loop
    # would add them. Element e's block (row e or e + 1, DOFs 2e..2e+3) lies 2n + 2 entries
    # after element e-1's in the flat array: one strided view holds every element's block.
    flat = out.reshape(-1)
    step = (2 * n + 2) * flat.strides[0], flat.strides[0]
    right, left = as_strided(flat[2 * n:], (n - 1, 4), step), as_strided(flat, (n - 1, 4), step)
    right += ke[:, 3]
    left -= ke[:, 1]
    out[1:-1] /= 2.0  # inner nodes: the mean of the two elements' values
    return out


def outer_fibre_factor(modal: BatModal, layer: int = -1, sec: Section | None = None,
                       stack: list[Layer] | None = None) -> np.ndarray:
    """(n_nodes,) stress per unit moment (1/m^3) at a layer's outer fibre: E r_out / EI.

    layer -1 is the outermost present at each node (a sleeve where it covers the bat, the
    core beyond it: a sleeve's layer has zero thickness and modulus outside its extent), 0
    the core (the wood). sec, stack: the section and layers at the beam's nodes, if made.
    """
    return fibre_factor(modal.bat, modal.beam.x, layer, sec, stack)


def fibre_factor(bat: Bat, x: np.ndarray, layer: int = -1, sec: Section | None = None,
                 stack: list[Layer] | None = None) -> np.ndarray:
    """outer_fibre_factor (1/m^3) of the bat at positions x (m from the knob), each
    position's from its own section alone."""
    sec = section(bat, x) if sec is None else sec
    stack = layers(bat, x) if stack is None else stack
    return _fibre_of(stack, sec.EI, layer)


def _fibre_of(stack: list[Layer], ei: np.ndarray, layer: int) -> np.ndarray:
    """fibre_factor (1/m^3) from the layers and the bending stiffness EI (N m^2) there."""
    if layer != -1:
        return stack[layer].E * stack[layer].r_outer / ei
    e, r = stack[0].E, stack[0].r_outer
    for outer in stack[1:]:
        present = outer.r_outer > outer.r_inner
        e = np.where(present, outer.E, e)
        r = np.where(present, outer.r_outer, r)
    return e * r / ei


def _fibre_factors(bat: Bat, x: np.ndarray, n_elements: int) -> tuple[np.ndarray, np.ndarray]:
    """(outermost layer's, core's) fibre_factor at x: those at the nodes of the uniform mesh
    of n_elements (made once per bat), the others (an impact location's node) computed."""
    uniform, outer_u, core_u = _uniform_fibre_factors(bat, n_elements)
    j = np.minimum(np.searchsorted(uniform, x), len(uniform) - 1)
    fresh = np.flatnonzero(uniform[j] != x)
    outer, core = outer_u[j], core_u[j]
    if len(fresh):
        outer[fresh], core[fresh] = _fibre_pair(bat, x[fresh])
    return outer, core


@lru_cache(maxsize=CACHE_SIZE)
def _uniform_fibre_factors(bat: Bat, n_elements: int) -> tuple[np.ndarray, ...]:
    """The nodes of the bat's uniform mesh of n_elements and the fibre factors there."""
    x = uniform_beam(bat, n_elements).x
    outer, core = _fibre_pair(bat, x)
    for arr in (outer, core):  # kept: read-only, as the x beside them
        arr.setflags(write=False)
    return x, outer, core


def _fibre_pair(bat: Bat, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(outermost layer's, core's) fibre_factor at x, the section and layers made once."""
    # Made once for both layers: a braided sleeve's moduli cost ~12 ms at the beam's nodes.
    stack = layers(bat, x)
    # EI as section() sums it (the same products, added layer by layer in the same order
    # onto zeros): the section's other properties are not needed here.
    ei = np.zeros_like(x)
    for lay in stack:
        ei += lay.E * annulus(lay.r_outer, lay.r_inner)[1]
    return _fibre_of(stack, ei, -1), _fibre_of(stack, ei, 0)


@dataclass(frozen=True)
class ResponseMaps:
    """Linear maps from modal coordinates: pivot reaction (N per q, q', q''), stress (Pa per q)."""

    pivot_q: np.ndarray  # (nm,)
    pivot_qd: np.ndarray  # (nm,) the grips' dashpots (zeros for the pin)
    pivot_qdd: np.ndarray  # (nm,) the pin's inertia term (zeros for grips)
    stress_q: np.ndarray  # (n_nodes, nm): outer-fibre stress per modal coordinate
    core_stress_q: np.ndarray  # (n_nodes, nm): the core's (wood's) outer fibre
    damped: DampedModes | None = None  # the grip's coupled system; None for the pin
    # The model's target with the bat at rest, validated once (swing_target sets the
    # swing's rate on it), and the stress maps transposed, (nm, n_nodes) C-contiguous, as
    # pinned_response's block products take them.
    at_rest: ModalTarget | None = None
    stress_t: np.ndarray | None = None
    core_stress_t: np.ndarray | None = None
    # The last few swings' targets and their energies, by the swing's rate (rad/s): a
    # session's or a bench's shots at one location repeat the rate (see swing_target).
    swings: dict = field(default_factory=dict, compare=False, repr=False)


@dataclass(frozen=True)
class Swing:
    """The model's target swinging at one rate, and its energies at first contact (J)."""

    target: ModalTarget
    energy_in: tuple[float, float]  # (rigid, vibration), as ledger_terms splits them


@dataclass(frozen=True)
class DampedModes:
    """The flexible modes with the grip's dashpot, y = [q; q'] = V z, z' = lam z + b F."""

    flexible: np.ndarray  # (nm,) bool: the modes in the coupled system (omega > 0)
    lam: np.ndarray  # (2 nf,) complex eigenvalues (1/s)
    vec: np.ndarray  # (2 nf, 2 nf) complex eigenvectors V
    inv: np.ndarray  # V^-1
    b: np.ndarray  # (2 nf,) V^-1 [0; -phi]


def damped_modes(modal: BatModal) -> DampedModes:
    """The complex modes of q'' + C q' + omega^2 q = -phi F over the flexible modes.

    C = 2 zeta omega (the barrel's shell modes' own damping, diagonal) + c psi psi^T (the
    grip's dashpot). The rigid rotation does not move the pivot (psi = 0 there) and has no
    modal damping, so it stays out of the coupled system and keeps its undamped exact step.
    """
    flexible = modal.omega > 0.0
    nf = int(flexible.sum())
    psi = modal.pivot_shape[flexible]
    omega = modal.omega[flexible]
    a = np.zeros((2 * nf, 2 * nf))
    a[:nf, nf:] = np.eye(nf)
    a[nf:, :nf] = -np.diag(omega**2)
    a[nf:, nf:] = (-modal.grip.damping_N_s_m * np.outer(psi, psi)
                   - np.diag(2.0 * modal.zeta[flexible] * omega))
    lam, vec = np.linalg.eig(a)
    inv = np.linalg.inv(vec)
    force_in = np.concatenate([np.zeros(nf), -modal.contact_phi[flexible]])
    return DampedModes(flexible, lam, vec, inv, inv @ force_in)


def response_maps(modal: BatModal) -> ResponseMaps:
    """The maps of a modal model; made once and kept with the model (modal.derived)."""
    maps = modal.derived.get("response_maps")
    if maps is None:
        maps = modal.derived.setdefault("response_maps", _maps(modal))
    return maps


def _maps(modal: BatModal) -> ResponseMaps:
    """response_maps, computed."""
    free = modal.free
    nm = len(modal.omega)
    nbeam = 2 * len(modal.beam.x)
    full_shapes = np.zeros((modal.n_dofs, nm))
    full_shapes[free] = modal.shapes
    mom = moment_matrix(modal) @ full_shapes[:nbeam]  # (n_nodes, nm)
    outer, inner = _fibre_factors(modal.bat, modal.beam.x, modal.n_elements)
    stress = mom * outer[:, None]
    # Without a sleeve both fibres are the one layer's: the core's map is the outer one.
    core = stress if np.array_equal(outer, inner) else mom * inner[:, None]
    if modal.grip is None:
        pivot = (_pivot_row(modal, 0) @ modal.shapes, np.zeros(nm),
                 _pivot_row(modal, 1) @ modal.shapes)
        damped = None
    else:
        # The grip's force on the bat: -k w_p - c w_p'.
        psi = modal.pivot_shape
        pivot = (-modal.grip.stiffness_N_m * psi, -modal.grip.damping_N_s_m * psi,
                 np.zeros(nm))
        damped = damped_modes(modal)
    stress_t = np.ascontiguousarray(stress.T)
    core_t = stress_t if core is stress else np.ascontiguousarray(core.T)
    for arr in (*pivot, stress, core, stress_t, core_t):
        arr.setflags(write=False)
    return ResponseMaps(*pivot, stress, core, damped, _at_rest(modal), stress_t, core_t)


def _at_rest(modal: BatModal) -> ModalTarget:
    """modal.target(0.0), made from the model's arrays without ModalTarget's checks: the
    eigen-solution's frequencies are >= 0 (the rotation's exactly 0), its shapes finite and
    the shell's damping ratios in [0, 1) by construction (solver/batmodal.py, shell.py); the
    contact's mode values are checked, as the one product made here."""
    nm = len(modal.omega)
    # Contiguous as the kernels take them (no copy where they already are, as a bat's are).
    omega, phi = np.ascontiguousarray(modal.omega), np.ascontiguousarray(modal.contact_phi)
    zeta = modal.zeta
    if not np.isfinite(phi).all():
        raise ModelError(f"the modal model of '{modal.bat.name}' at {modal.location_m:g} m "
                         "has non-finite mode values at the contact")
    zeros = np.zeros(nm)
    rigid = np.zeros(nm, dtype=bool)
    rigid[0] = True  # as BatModal.target marks it: the rotation about the pivot
    for arr in (omega, phi, zeta, zeros, rigid):
        arr.setflags(write=False)
    return ModalTarget.of_checked(omega, phi, zeros, zeros, rigid, zeta)


def _pivot_row(modal: BatModal, which: int) -> np.ndarray:
    """K's (which 0) or M's (1) row at the pinned DOF over the free DOFs: K_full[p, free]'s
    entries to the bit, from the beam's band where the model was solved on it (the pivot's
    row couples only to beam DOFs)."""
    if modal.full is not None:
        return modal.full[which][modal.pivot_dof, modal.free]
    band = modal.beam.k_band if which == 0 else modal.beam.m_band
    p, kd, free = modal.pivot_dof, band.shape[1] - 1, modal.free
    cols = np.arange(max(p - kd, 0), min(p + kd, band.shape[0] - 1) + 1)
    at = np.minimum(np.searchsorted(free, cols), len(free) - 1)
    kept = free[at] == cols  # the band's columns that are free DOFs
    row = np.zeros(len(free))
    row[at[kept]] = band[np.minimum(p, cols[kept]), np.abs(p - cols[kept])]
    return row


# Swings kept per model: a few rates cover a session's or a study's repeated shots, and a
# sweep of rates (a target ~3 KB each) does not grow the model without bound.
SWINGS_KEPT = 4


def swing_target(modal: BatModal, omega_rad_s: float) -> ModalTarget:
    """modal.target(omega_rad_s), the bat swinging at omega_rad_s (rad/s) about the pivot,
    made from the model's target at rest (kept with its response maps)."""
    return swing(modal, omega_rad_s).target


def swing(modal: BatModal, omega_rad_s: float) -> Swing:
    """The model's Swing at omega_rad_s (rad/s): made once per rate, the last few kept."""
    kept = response_maps(modal).swings
    key = float(omega_rad_s).hex()  # by the bits: -0.0 and 0.0 make different rates' signs
    out = kept.get(key)
    if out is None:
        rest = response_maps(modal).at_rest
        qd0 = np.zeros(rest.n_modes)
        qd0[0] = omega_rad_s * np.sqrt(modal.moi_kgm2)  # as BatModal.target writes it
        target = rest.with_rates(qd0)
        target.initial_energies  # noqa: B018 - made now, before the FE run, caches warm
        out = Swing(target, mode_energies(modal, target.q0, target.qd0))
        # The oldest go first; over a snapshot of the keys and without raising, so that
        # threads sharing the model (the kernels release the GIL) cannot trip each other.
        for old in list(kept)[:max(len(kept) - SWINGS_KEPT + 1, 0)]:
            kept.pop(old, None)
        kept[key] = out
    return out


def bat_response(modal: BatModal, omega1: float, t: np.ndarray, force: np.ndarray) -> BatResponse:
    """Pivot reaction and peak outer-fibre bending stress of a bat under contact force F(t)."""
    at = swing(modal, omega1)
    target = at.target
    nt, nm = len(t), len(modal.omega)
    t = np.ascontiguousarray(t, dtype=np.float64)
    force = np.ascontiguousarray(force, dtype=np.float64)
    maps = response_maps(modal)
    if maps.damped is None:
        # At the pinned DOF the equation of motion reads K u + M u'' = R, the force the pin
        # exerts on the bat (+z, the swing direction; the ball pushes along -z). The modal
        # damping is the shell modes', whose DOFs do not touch the pivot's: no C u' term.
        # One pass over the samples: no (samples x modes) history is stored.
        reaction = np.empty(nt)
        stress = np.empty(len(modal.beam.x))
        sleeved = modal.bat.sleeves != ()
        core = np.empty(len(modal.beam.x)) if sleeved else stress
        q_end, qd_end = np.empty(nm), np.empty(nm)
        work, structural, reaction_max = pinned_response(
            target.omega_rad_s, target.zeta, target.phi, target.q0, target.qd0, t, force,
            maps.pivot_q, maps.pivot_qdd, maps.stress_t, maps.core_stress_t, sleeved,
            reaction, stress, core, q_end, qd_end)
        return BatResponse(t, reaction, modal.beam.x, stress, q_end, qd_end, core,
                           ledger_terms(at.energy_in, mode_energies(modal, q_end, qd_end),
                                        work, 0.0, 0.0, structural), reaction_max)
    q = np.empty((nt, nm))
    qd = np.empty((nt, nm))
    _damped_history(maps.damped, target.phi, target.q0, target.qd0, t, force, q, qd)
    reaction = q @ maps.pivot_q + qd @ maps.pivot_qd
    stress = _peak_abs(q, maps.stress_q)
    core = stress if modal.bat.sleeves == () else _peak_abs(q, maps.core_stress_q)
    return BatResponse(t, reaction, modal.beam.x, stress, q[-1].copy(), qd[-1].copy(), core,
                       response_ledger(modal, target.phi, t, force, q, qd),
                       float(np.max(np.abs(reaction))))


def _peak_abs(q: np.ndarray, per_q: np.ndarray) -> np.ndarray:
    """(n_nodes,) max over time of |q per_q^T|: the history of each node's stress, peaked."""
    history = q @ per_q.T
    return np.abs(history, out=history).max(axis=0)


def _damped_history(d: DampedModes, phi: np.ndarray, q0: np.ndarray, qd0: np.ndarray,
                    t: np.ndarray, force: np.ndarray, q: np.ndarray, qd: np.ndarray) -> None:
    """Fill q, qd (nt, nm): the rigid modes' exact constant-force steps, the rest in z."""
    f = d.flexible
    nf = int(f.sum())
    z = np.empty((len(t), 2 * nf), dtype=np.complex128)
    complex_mode_history(d.lam, d.b, d.inv @ np.concatenate([q0[f], qd0[f]]), t, force, z)
    y = (z @ d.vec.T).real
    q[:, f] = y[:, :nf]
    qd[:, f] = y[:, nf:]
    rigid = ~f
    h = np.diff(t)
    g = -np.outer(0.5 * (force[1:] + force[:-1]), phi[rigid])  # (nt-1, n_rigid)
    qd[0, rigid] = qd0[rigid]
    qd[1:, rigid] = qd0[rigid] + np.cumsum(g * h[:, None], axis=0)
    q[0, rigid] = q0[rigid]
    q[1:, rigid] = q0[rigid] + np.cumsum(qd[:-1, rigid] * h[:, None]
                                         + 0.5 * g * (h * h)[:, None], axis=0)


def response_ledger(modal: BatModal, phi: np.ndarray, t: np.ndarray, force: np.ndarray,
                    q: np.ndarray, qd: np.ndarray) -> dict[str, float]:
    """The bat's energy over the response window (J): in + ball's work = out + losses.

    The ball's work is -sum F dw with the force held at each step's mean (as the history
    integrates it); the losses, the grip's dashpot c (w_p')^2 and the barrel's modal
    damping sum 2 zeta omega (q')^2, are integrated by the trapezoidal rule on their own, so
    the residual checks the damped integration. grip_stored_J (the spring's energy at the
    end) is part of bat_vibration_J.
    """
    def integral(rate: np.ndarray) -> float:
        return float(np.sum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t)))

    w = q @ phi
    work = float(-(0.5 * (force[1:] + force[:-1])) @ np.diff(w))
    lost = 0.0
    stored = 0.0
    if modal.grip is not None:
        psi = modal.pivot_shape
        lost = integral(modal.grip.damping_N_s_m * (qd @ psi) ** 2)
        stored = 0.5 * modal.grip.stiffness_N_m * float(q[-1] @ psi) ** 2
    zeta = modal.zeta
    structural = integral(qd**2 @ (2.0 * zeta * modal.omega)) if np.any(zeta > 0.0) else 0.0
    return ledger_terms(mode_energies(modal, q[0], qd[0]),
                        mode_energies(modal, q[-1], qd[-1]), work, lost, stored, structural)


def mode_energies(modal: BatModal, q: np.ndarray, qd: np.ndarray) -> tuple[float, float]:
    """(rigid, vibration) energy (J) of a modal state q, qd of the model's modes."""
    omega = modal.omega
    e = 0.5 * qd**2 + 0.5 * (omega * q) ** 2
    first = modal.derived.get("rigid_first")
    if first is None:  # is the one rigid mode mode 0 (the rotation)? Once per model.
        rigid = omega == 0.0
        first = modal.derived.setdefault("rigid_first", bool(rigid[0] and not rigid[1:].any()))
    if first:
        return float(e[0]), float(e[1:].sum())  # the masks' sums, over a view, no copies
    rigid = omega == 0.0
    return float(e[rigid].sum()), float(e[~rigid].sum())


def ledger_terms(energy_in: tuple[float, float], energy_out: tuple[float, float], work: float,
                 lost: float, stored: float, structural: float) -> dict[str, float]:
    """response_ledger's dict (J) from the (rigid, vibration) energies at both ends and the
    integrated terms."""
    rigid_in, vib_in = energy_in
    rigid_out, vib_out = energy_out
    return {"bat_in_J": rigid_in + vib_in, "work_by_ball_J": work, "bat_rigid_J": rigid_out,
            "bat_vibration_J": vib_out, "grip_stored_J": stored, "grip_dissipated_J": lost,
            "dissipated_structural_J": structural,
            "residual_J": rigid_in + vib_in + work - rigid_out - vib_out - lost - structural}
