"""The barrel of a hollow bat as a thin cylindrical shell: Flügge's modes, seen from a contact.

The barrel, from the end of the taper to the start of the end's rounding, is taken as a
uniform cylinder of mid-surface radius R, wall h and length L, simply supported at both ends
(shear diaphragms: w = v = 0, free to move axially; the taper's cone and the end cap resist
ovalisation far more than the open barrel). Its modes are
    u = A cos(lam x/R) cos(n th),  v = B sin(lam x/R) sin(n th),  w = C sin(lam x/R) cos(n th),
lam = m pi R / L, and Flügge's equations reduce to the symmetric 3x3 eigenproblem
(C - Delta I) (A, B, C) = 0, Delta = rho (1 - nu^2) R^2 omega^2 / E (Leissa, Vibration of
Shells, NASA SP-288, 1973, ch. 2), with k = h^2 / (12 R^2):
    C11 = lam^2 + (1 - nu)/2 n^2 (1 + k)       C12 = (1 + nu)/2 lam n
    C22 = (1 - nu)/2 lam^2 (1 + 3k) + n^2      C13 = nu lam + k (lam^3 - (1 - nu)/2 lam n^2)
    C33 = 1 + k ((lam^2 + n^2)^2 - 2 n^2 + 1)  C23 = n + k (3 - nu)/2 lam^2 n
The lowest of the three roots is the flexural (w-dominant) mode. For lam -> 0 it is
Rayleigh's inextensional ring, Delta = k n^2 (n^2 - 1)^2 / (n^2 + 1) (solver/hoop.py's
formula with 1 - nu^2); for large n it tends to Donnell's closed form.

Each mode's generalised mass referred to w at its antinode is
rho h pi R L / 2 (A^2 + B^2 + C^2) / C^2 (all three functions square-average to 1/2 along
x, cos^2 and sin^2 average to 1/2 around). The ball presses on a patch: taken as uniform
over +-a axially and +-a/R around, the patch-averaged shape is
psi = sin(lam (x_c - x_a)/R) sinc(lam a/R) sinc(n a/R), which is both the mode's share of
the contact force and its share of the contact displacement. n = 0 and 1 are left out:
n = 1 is the beam's bending, already in the beam; n = 0's radial branch (breathing) lies
above 20 kHz in a bat's barrel. Each mode is damped by the alloy's loss factor eta
(zeta = eta / 2 at resonance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import NamedTuple

import numpy as np

N_RANGE = (2, 8)  # circumferential orders kept (inclusive)
M_MAX = 5  # axial orders kept
MAX_FREQ_HZ = 30e3  # modes above this respond quasi-statically over a ~1 ms contact and
# their static compliance is small (< 2 % of the (2,1)'s at mid-barrel): left out
MIN_PARTICIPATION = 0.02  # a mode this little excited at the patch is left out
FLAT_TOLERANCE = 1e-3  # the barrel is where d is within this fraction of its largest value
DEFAULT_PATCH_M = 0.020  # contact-patch half-width (m); see docs/physics.md section 3


def flugge_matrix(lam: float, n: int, nu: float, k: float) -> np.ndarray:
    """Flügge's symmetric 3x3 stiffness of the (lam, n) simply supported mode (dimensionless)."""
    a = 0.5 * (1.0 - nu)
    c11 = lam**2 + a * n**2 * (1.0 + k)
    c12 = 0.5 * (1.0 + nu) * lam * n
    c13 = nu * lam + k * (lam**3 - a * lam * n**2)
    c22 = a * lam**2 * (1.0 + 3.0 * k) + n**2
    c23 = n + k * 0.5 * (3.0 - nu) * lam**2 * n
    c33 = 1.0 + k * ((lam**2 + n**2) ** 2 - 2.0 * n**2 + 1.0)
    return np.array([[c11, c12, c13], [c12, c22, c23], [c13, c23, c33]])


def frequency_parameter(lam: float, n: int, nu: float, k: float) -> tuple[float, np.ndarray]:
    """Lowest root Delta of Flügge's determinant and its (A, B, C) amplitudes (C = 1)."""
    vals, vecs = np.linalg.eigh(flugge_matrix(lam, n, nu, k))
    vec = vecs[:, 0] / vecs[2, 0]
    return float(vals[0]), vec


@dataclass(frozen=True)
class Cylinder:
    """A uniform cylinder: mid-surface radius, wall, length (m), E (Pa), rho (kg/m^3), nu."""

    radius_m: float
    wall_m: float
    length_m: float
    modulus_pa: float
    density: float
    nu: float

    def omega(self, m: int, n: int) -> tuple[float, np.ndarray]:
        """Circular frequency (rad/s) of the (n, m) flexural mode and its amplitudes (w = 1),
        read-only: solved once per cylinder and mode (every impact on a barrel asks for
        the same modes)."""
        return _cylinder_mode(self, m, n)

    def _solve(self, m: int, n: int) -> tuple[float, np.ndarray]:
        """omega's mode, solved."""
        lam = m * math.pi * self.radius_m / self.length_m
        k = self.wall_m**2 / (12.0 * self.radius_m**2)
        delta, amp = frequency_parameter(lam, n, self.nu, k)
        scale = self.modulus_pa / (self.density * (1.0 - self.nu**2) * self.radius_m**2)
        amp.setflags(write=False)
        return math.sqrt(delta * scale), amp

    def modal_mass(self, amp: np.ndarray) -> float:
        """Generalised mass (kg) of a mode of amplitudes (A, B, 1), referred to w's antinode."""
        shell = self.density * self.wall_m * math.pi * self.radius_m * 0.5 * self.length_m
        return shell * float(amp @ amp)


@lru_cache(maxsize=1024)
def _cylinder_mode(cylinder: Cylinder, m: int, n: int) -> tuple[float, np.ndarray]:
    """Cylinder.omega's mode, kept per (cylinder, m, n) (~40 us to solve, ~30 per impact)."""
    return cylinder._solve(m, n)


class ShellMode(NamedTuple):
    """One barrel mode seen at an impact: order, frequency (Hz), mass (kg), share at the patch.

    A named tuple (immutable, like a frozen dataclass): a location makes some twenty, and a
    tuple is made in a third of a dataclass's time.
    """

    n: int
    m: int
    freq_hz: float
    mass_kg: float  # generalised mass referred to the antinode's w
    participation: float  # psi: patch-averaged mode shape at the contact (1 at an antinode)
    zeta: float  # modal damping ratio


@dataclass(frozen=True)
class BarrelShell:
    """The barrel's modes excited at one impact point, and the cylinder they belong to."""

    cylinder: Cylinder
    barrel_m: tuple[float, float]
    modes: tuple[ShellMode, ...]

    @property
    def freq21_hz(self) -> float:
        """The (n = 2, m = 1) mode's frequency (Hz): the barrel's 'hoop' mode."""
        return self.cylinder.omega(1, 2)[0] / (2.0 * math.pi)


def barrel_span(profile_x: np.ndarray, profile_d: np.ndarray) -> tuple[float, float]:
    """(start, end) in m of the barrel: the profile points within 0.1 % of the largest d."""
    flat = np.flatnonzero(profile_d >= (1.0 - FLAT_TOLERANCE) * profile_d.max())
    return float(profile_x[flat[0]]), float(profile_x[flat[-1]])


def _sinc(x: float) -> float:
    return 1.0 if abs(x) < 1e-12 else math.sin(x) / x


def barrel_cylinder(x_a: float, x_b: float, xs: np.ndarray, d: np.ndarray, t: np.ndarray,
                    modulus_pa: float, density: float, nu: float) -> Cylinder:
    """The uniform cylinder of the barrel (x_a, x_b): mean outer d and wall over the span."""
    inside = (xs >= x_a) & (xs <= x_b)
    if not inside.any():  # a barrel narrower than the sampling: its middle stands for it
        inside = np.abs(xs - 0.5 * (x_a + x_b)) == np.abs(xs - 0.5 * (x_a + x_b)).min()
    d_mean = float(d[inside].mean())
    t_mean = float(t[inside].mean())
    return Cylinder(0.5 * (d_mean - t_mean), t_mean, x_b - x_a, modulus_pa, density, nu)


def shell_modes(location_m: float, barrel: tuple[float, float], cylinder: Cylinder,
                patch_m: float, loss_factor: float) -> BarrelShell:
    """The barrel's modes at an impact at location_m (m from the knob); none if off the barrel."""
    x_a, x_b = barrel
    modes: list[ShellMode] = []
    if x_a < location_m < x_b:
        zeta = 0.5 * loss_factor
        for n, m, k_ax, axial, around, freq_hz, mass in _mode_table(cylinder, patch_m):
            psi = math.sin(k_ax * (location_m - x_a)) * axial * around
            if abs(psi) < MIN_PARTICIPATION:
                continue
            modes.append(ShellMode(n, m, freq_hz, mass, psi, zeta))
    return BarrelShell(cylinder, barrel, tuple(modes))


# One row of _mode_table: n, m, axial wavenumber, axial and circumferential sincs, Hz, kg.
_ModeRow = tuple[int, int, float, float, float, float, float]


@lru_cache(maxsize=64)
def _mode_table(cylinder: Cylinder, patch_m: float) -> tuple[_ModeRow, ...]:
    """What shell_modes needs of each (n, m) mode below MAX_FREQ_HZ, whatever the impact
    point: n, m, the axial wavenumber (1/m), the patch's axial and circumferential sincs,
    the frequency (Hz) and the generalised mass (kg)."""
    r, length = cylinder.radius_m, cylinder.length_m
    table: list[_ModeRow] = []
    for n in range(N_RANGE[0], N_RANGE[1] + 1):
        around = _sinc(n * patch_m / r)
        for m in range(1, M_MAX + 1):
            k_ax = m * math.pi / length
            omega, amp = cylinder.omega(m, n)
            if omega > 2.0 * math.pi * MAX_FREQ_HZ:
                continue
            table.append((n, m, k_ax, _sinc(k_ax * patch_m), around, omega / (2.0 * math.pi),
                          cylinder.modal_mass(amp)))
    return tuple(table)


def local_compliance(shell: BarrelShell) -> float:
    """Static compliance (m/N) of the barrel at the patch: the sum of psi^2 / (M omega^2)."""
    return float(sum(md.participation**2 / (md.mass_kg * (2.0 * math.pi * md.freq_hz) ** 2)
                     for md in shell.modes))
