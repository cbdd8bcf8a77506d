"""Herrmann-Peterson recursion for the deviatoric stress under G(t) of Eq 1 (one Maxwell arm).

With G(t) = Ginf + (G0 - Ginf) exp(-beta t) the hereditary integral
s(t) = 2 int_0^t G(t - tau) de/dtau dtau splits into an elastic arm and one Maxwell arm:
s = 2 Ginf e + 2 (G0 - Ginf) h, where h(t) = int_0^t exp(-beta (t - tau)) de/dtau dtau is the
elastic strain of the arm's spring. Over a step of length dt in which the strain rate is
constant (the explicit solver's assumption), h is advanced exactly by

    h_new = decay * h_old + phi * de,   decay = exp(-beta dt),   phi = (1 - decay) / (beta dt),

so the recursion is exact for piecewise-linear strain histories. The arm's dashpot dissipates
2 (G0 - Ginf) beta h:h per unit volume and time, which the energy ledger integrates.
The functions are numba-compiled; the FE kernel (ballfe_element.py) calls them as they are,
applying the recursion to the isochoric Green strain Cbar/2, its finite-strain extension.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# The Maxwell helpers are compiled in every process that compiles a kernel calling them,
# never loaded from numba's cache. element_update compiled in a process that had loaded
# them from the cache (one that had called them alone before) came out as other machine
# code, whose impacts differed from a fresh compile's by 1-2 ulp, and the first process to
# compile element_update wrote that variant into the cache for all the others. Why numba
# makes other code then is not known (a reviewer found the helpers inlined in both); that
# it does not with them uncached is tested (tests/test_solver_kernelcache.py). A cached
# caller holds their code, so loading it compiles nothing.
CALLEES_UNCACHED = ("maxwell_coefficients", "maxwell_update", "maxwell_dissipation_rate")


@numba.njit(cache=False, nogil=True)  # see CALLEES_UNCACHED
def maxwell_coefficients(beta_per_s: float, dt_s: float) -> tuple[float, float]:
    """(decay, phi) of one step dt (s) for decay rate beta (1/s); both -> 1 as beta dt -> 0."""
    x = beta_per_s * dt_s
    decay = math.exp(-x)
    if x < 1e-5:
        # (1 - e^-x)/x by its series: the direct form loses digits to cancellation here.
        phi = 1.0 - 0.5 * x + x * x / 6.0
    else:
        phi = -math.expm1(-x) / x
    return decay, phi


@numba.njit(cache=False, nogil=True)  # see CALLEES_UNCACHED
def maxwell_update(h: float, de: float, decay: float, phi: float) -> float:
    """Arm strain after a step: old arm strain h, strain increment de over the step (-)."""
    return decay * h + phi * de


@numba.njit(cache=False, nogil=True)  # see CALLEES_UNCACHED
def maxwell_dissipation_rate(h_sq: float, g0_pa: float, ginf_pa: float, beta_per_s: float) -> float:
    """Power dissipated by the arm's dashpot (W/m^3) for h:h = h_sq (tensor contraction)."""
    return 2.0 * (g0_pa - ginf_pa) * beta_per_s * h_sq


@numba.njit(cache=True, nogil=True)
def shear_stress_history(
    strain: np.ndarray,
    dt_s: float,
    g0_pa: float,
    ginf_pa: float,
    beta_per_s: float,
) -> np.ndarray:
    """Deviatoric stress (Pa) for a strain component sampled every dt_s, starting unstrained.

    strain: (n,) deviatoric tensor strain e(t_k), t_k = k dt_s, strain[0] the state at t = 0.
    Returns s(t_k) = 2 Ginf e + 2 (G0 - Ginf) h, (n,), by the recursion above.
    """
    n = strain.shape[0]
    out = np.empty(n)
    decay, phi = maxwell_coefficients(beta_per_s, dt_s)
    h = 0.0
    e_prev = 0.0
    for k in range(n):
        # The first sample may already be strained: that is a step at t = 0, taken whole by h.
        de = strain[k] - e_prev
        h = maxwell_update(h, de, decay, phi) if k > 0 else de
        e_prev = strain[k]
        out[k] = 2.0 * ginf_pa * strain[k] + 2.0 * (g0_pa - ginf_pa) * h
    return out
