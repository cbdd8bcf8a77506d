"""The barrel's lowest hoop (ovalisation) mode of a hollow bat, as a spring-mass.

The mode is the (n = 2, m = 1) mode of the barrel as a cylinder: ovalisation around the
circumference, one half-sine along the barrel's length L_b (Russell's "hoop mode"). Its
frequency is the thin ring's inextensional n = 2 frequency (Soedel, Vibrations of Shells and
Plates, ch. 5), omega^2 = E t^2 / (12 rho R^4) * n^2 (n^2 - 1)^2 / (n^2 + 1), R the
mid-surface radius and t the wall: for a barrel several diameters long the axial membrane
term of the (2, 1) mode adds only ~5 % to omega^2 (Donnell: lambda^4 / (lambda^2 + n^2)^2
against t^2 (lambda^2 + n^2)^2 / 12 R^2, lambda = pi R / L_b), so the ring's value is used.
Referred to the radial displacement at the antinode, its generalised mass is
rho t pi R (1 + 1/n^2) L_b / 2 (the tangential motion of an inextensional mode is w/n;
the half-sine's square averages 1/2). An impact at x excites it through
phi(x) = sin(pi (x - x_a) / L_b): mass and stiffness seen at the contact point are m / phi^2
and k / phi^2, so the trampoline fades toward the taper and the end cap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

N_HOOP = 2  # ovalisation: the lowest-frequency ring mode
BARREL_FRACTION = 0.95  # the barrel is where d >= this fraction of the largest diameter
MIN_PARTICIPATION = 0.1  # below this the hoop is left out (the contact is on the beam)


@dataclass(frozen=True)
class HoopMode:
    """Hoop mode seen at an impact point: mass (kg), stiffness (N/m), frequency (Hz)."""

    mass_kg: float
    stiffness_N_m: float  # noqa: N815
    freq_hz: float
    participation: float  # phi at the impact point (1 at the antinode)
    barrel_m: tuple[float, float]  # (start, end) of the barrel, m from the knob


def ring_frequency(d_outer_m: float, wall_m: float, modulus_pa: float, density: float) -> float:
    """Circular frequency (rad/s) of the n = 2 ring mode of outer diameter d and wall t."""
    r_mid = 0.5 * (d_outer_m - wall_m)
    n2 = N_HOOP * N_HOOP
    return math.sqrt(modulus_pa * wall_m**2 / (12.0 * density * r_mid**4)
                     * n2 * (n2 - 1) ** 2 / (n2 + 1))


def barrel_span(x: np.ndarray, d: np.ndarray) -> tuple[float, float]:
    """(start, end) in m of the barrel: from where d first reaches 95 % of its maximum."""
    big = np.flatnonzero(d >= BARREL_FRACTION * d.max())
    return float(x[big[0]]), float(x[-1])


@dataclass(frozen=True)
class Ring:
    """The barrel's ring mode, whatever the impact point: span (m from the knob), generalised
    mass (kg) referred to the antinode, circular frequency (rad/s)."""

    barrel_m: tuple[float, float]
    mass_kg: float
    omega_rad_s: float


def barrel_ring(x: np.ndarray, d: np.ndarray, t: np.ndarray, modulus_pa: float,
                density: float) -> Ring:
    """The barrel's ring mode from the bat's d(x), t(x) tables (m)."""
    x_a, x_b = barrel_span(x, d)
    length = x_b - x_a
    mid = 0.5 * (x_a + x_b)
    d_mid = float(np.interp(mid, x, d))
    t_mid = float(np.interp(mid, x, t))
    omega = ring_frequency(d_mid, t_mid, modulus_pa, density)
    r_mid = 0.5 * (d_mid - t_mid)
    mass = density * t_mid * math.pi * r_mid * (1.0 + 1.0 / N_HOOP**2) * 0.5 * length
    return Ring((x_a, x_b), mass, omega)


def ring_at(location_m: float, ring: Ring) -> HoopMode | None:
    """The ring mode seen at an impact point (m from the knob); None if off the barrel."""
    x_a, x_b = ring.barrel_m
    length = x_b - x_a
    phi = math.sin(math.pi * (location_m - x_a) / length) if x_a < location_m < x_b else 0.0
    if phi < MIN_PARTICIPATION:
        return None
    m_seen = ring.mass_kg / phi**2
    omega = ring.omega_rad_s
    return HoopMode(m_seen, m_seen * omega**2, omega / (2.0 * math.pi), phi, (x_a, x_b))
