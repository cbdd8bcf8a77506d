"""The struck body in modal form: rigid wall, free rigid mass, or a flexible bat's modes.

A linear target is written as n mass-normalised modes with coordinates q_k:
    q_k'' + 2 zeta_k omega_k q_k' + omega_k^2 q_k = -phi_k F,      w = sum_k phi_k q_k,
where F >= 0 is the compressive contact force (N) the ball exerts, pushing the target toward
-z, and w is the displacement (m, along z) of the contact point. The FE ball sees a flat
surface at z = w(t) (the bat is treated as locally flat). For a mode of generalised mass 1 kg
phi_k has units 1/sqrt(kg): a free mass M is one mode with omega = 0, phi = 1/sqrt(M).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import ModelError


def _vector(name: str, value: object, n: int | None) -> np.ndarray:
    """A finite float64 C-contiguous 1-D copy of value, of length n if n is given."""
    # np.array copies (always) into a C-ordered array, so the flat view is contiguous.
    arr = np.array(value, dtype=np.float64, order="C").reshape(-1)
    if n is not None and arr.shape[0] != n:
        raise ModelError(f"ModalTarget: {name} has {arr.shape[0]} entries, expected {n}")
    if not np.isfinite(arr).all():
        raise ModelError(f"ModalTarget: {name} has non-finite entries")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class ModalTarget:
    """Mass-normalised modes of the target seen from the contact point (SI units).

    omega_rad_s: (n,) natural circular frequencies (rad/s), 0 for rigid-body modes.
    phi: (n,) mode value at the contact point (1/sqrt(kg)); w = sum phi q.
    q0, qd0: (n,) initial modal coordinates (sqrt(kg) m) and their rates (sqrt(kg) m/s).
    rigid: (n,) bool, which modes are rigid-body (energy goes to the 'rigid' ledger line).
    zeta: (n,) modal damping ratios in [0, 1), None for none (rigid modes must have 0).
    """

    omega_rad_s: np.ndarray
    phi: np.ndarray
    q0: np.ndarray
    qd0: np.ndarray
    rigid: np.ndarray
    zeta: np.ndarray | None = None

    def __post_init__(self) -> None:
        omega = _vector("omega_rad_s", self.omega_rad_s, None)
        n = omega.shape[0]
        rigid = np.array(self.rigid, dtype=bool, order="C").reshape(-1)
        if rigid.shape[0] != n:
            raise ModelError(f"ModalTarget: rigid has {rigid.shape[0]} entries, expected {n}")
        rigid.setflags(write=False)
        if (omega < 0.0).any():
            raise ModelError("ModalTarget: omega_rad_s must be >= 0")
        if (omega[rigid] != 0.0).any():
            raise ModelError("ModalTarget: a rigid-body mode must have omega_rad_s = 0")
        object.__setattr__(self, "omega_rad_s", omega)
        object.__setattr__(self, "phi", _vector("phi", self.phi, n))
        object.__setattr__(self, "q0", _vector("q0", self.q0, n))
        object.__setattr__(self, "qd0", _vector("qd0", self.qd0, n))
        object.__setattr__(self, "rigid", rigid)
        zeta = _vector("zeta", np.zeros(n) if self.zeta is None else self.zeta, n)
        if ((zeta < 0.0) | (zeta >= 1.0)).any() or (zeta[rigid] != 0.0).any():
            raise ModelError("ModalTarget: zeta must be in [0, 1), and 0 for rigid-body modes")
        object.__setattr__(self, "zeta", zeta)

    def with_rates(self, qd0: np.ndarray) -> ModalTarget:
        """This target with the initial modal rates qd0 (sqrt(kg) m/s) in place of its own.

        The other arrays were validated when this target was made and are read-only, so
        they are shared, not checked again: a bat's swing changes only its rigid mode's
        rate, and a repeated impact pays for one array's check instead of six.
        """
        out = object.__new__(ModalTarget)
        out.__dict__.update(self.__dict__)
        out.__dict__.pop("initial_energies", None)  # this target's own, of its own rates
        object.__setattr__(out, "qd0", _vector("qd0", qd0, self.n_modes))
        return out

    @classmethod
    def of_checked(cls, omega_rad_s: np.ndarray, phi: np.ndarray, q0: np.ndarray,
                   qd0: np.ndarray, rigid: np.ndarray, zeta: np.ndarray) -> ModalTarget:
        """A target from arrays its maker has already made sound: float64 (rigid bool),
        1-D of one length, C-contiguous, read-only, finite, omega >= 0 and 0 at the rigid
        modes, zeta in [0, 1) and 0 there. A bat's modal model (solver/batmodal.py) makes
        its modes so; a repeated check costs an impact ~20 numpy calls."""
        out = object.__new__(cls)
        for name, value in (("omega_rad_s", omega_rad_s), ("phi", phi), ("q0", q0),
                            ("qd0", qd0), ("rigid", rigid), ("zeta", zeta)):
            object.__setattr__(out, name, value)
        return out

    @property
    def n_modes(self) -> int:
        """Number of modes."""
        return int(self.omega_rad_s.shape[0])

    @property
    def w0_m(self) -> float:
        """Initial contact-point displacement (m)."""
        return float(self.phi @ self.q0)

    @property
    def wd0_m_s(self) -> float:
        """Initial contact-point velocity (m/s, along z)."""
        return float(self.phi @ self.qd0)

    @cached_property
    def initial_energies(self) -> tuple[float, float]:
        """(rigid-mode, vibration-mode) energy (J) at first contact, energies(q0, qd0)."""
        return self.energies(self.q0, self.qd0)

    @cached_property
    def rigid_first(self) -> bool:
        """True if the one rigid mode is mode 0 (a bat's rotation), the rest vibration."""
        return self.n_modes > 1 and bool(self.rigid[0]) and not self.rigid[1:].any()

    def energies(self, q: np.ndarray, qd: np.ndarray) -> tuple[float, float]:
        """(rigid-mode, vibration-mode) energy (J) of a modal state q, qd."""
        kinetic = 0.5 * qd**2
        strain = 0.5 * (self.omega_rad_s * q) ** 2
        total = kinetic + strain
        if self.rigid_first:  # the same sums as the masks', over a view, without copies
            return float(total[0]), float(total[1:].sum())
        return float(total[self.rigid].sum()), float(total[~self.rigid].sum())


def rigid_wall() -> ModalTarget:
    """An immovable flat surface at z = 0 (no modes)."""
    empty = np.zeros(0)
    return ModalTarget(empty, empty, empty, empty, np.zeros(0, dtype=bool))


def free_mass(mass_kg: float, velocity_m_s: float = 0.0) -> ModalTarget:
    """A free rigid mass (kg) moving at velocity_m_s (m/s along z) at first contact."""
    if not (isinstance(mass_kg, int | float) and math.isfinite(mass_kg) and mass_kg > 0.0):
        raise ModelError(f"target mass {mass_kg!r} kg is not allowed: use a finite mass > 0")
    if not math.isfinite(velocity_m_s):
        raise ModelError(f"target velocity {velocity_m_s!r} m/s is not finite")
    root = math.sqrt(mass_kg)
    return ModalTarget(
        omega_rad_s=np.zeros(1),
        phi=np.array([1.0 / root]),
        q0=np.zeros(1),
        qd0=np.array([velocity_m_s * root]),
        rigid=np.ones(1, dtype=bool),
    )
