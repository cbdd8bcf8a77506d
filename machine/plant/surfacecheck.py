"""How far an impact surface is from the direct solver: random contacts, worst errors.

The targets (what a surface must hold to stand in for bat_impact in the machine's step):
hit speed within 0.5 % of v_h, or, where v_h is near 0 (the stationary bat's dead spots,
where the ball all but stops) and 0.5 % of it is below what the solver resolves, the ball's
velocity change u = v_h + v_p within 0.05 % of v_rel (a tenth of the target, on the
quantity v_h is differenced from); force impulse within 1 %; omega after within
max(1 % of |omega before - omega after|, 0.2 rad/s). The peak force is reported against
1 % too, but the direct solver's own peak scatters by 2-3 % between speeds 10 % apart
(the penalty contact's ringing), so no smooth surface follows it closer than that.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from solver.ball import Ball
from solver.bat import Bat
from solver.batimpact import BatImpact, bat_impact

from .impactsurface import PITCH_MAX_M_S, SWING_MAX_M_S, ImpactSurface

PITCH_MIN_M_S = 26.0
HIT_REL = 0.005
U_REL_FLOOR = 0.0005
IMPULSE_REL = 0.01
PEAK_REL = 0.01
OMEGA_REL = 0.01
OMEGA_ABS = 0.2


@dataclass(frozen=True)
class Contact:
    """One contact to compare: location (m from the knob), swing and pitch (m/s)."""

    location_m: float
    swing_m_s: float
    pitch_m_s: float


def random_contacts(surface: ImpactSurface, n: int, seed: int) -> list[Contact]:
    """n contacts over the domain: location uniform, a third with the bat at rest."""
    rng = np.random.default_rng(seed)
    locs = surface.spec.grid.locations_m
    out = []
    for _ in range(n):
        swing = 0.0 if rng.random() < 1 / 3 else float(rng.uniform(0.0, SWING_MAX_M_S))
        out.append(Contact(float(rng.uniform(locs[0], locs[-1])), swing,
                           float(rng.uniform(PITCH_MIN_M_S, PITCH_MAX_M_S))))
    return out


def _direct(job: tuple[Bat, Ball, str, Contact]) -> BatImpact:
    bat, ball, mesh, c = job
    return bat_impact(bat, ball, c.location_m, c.swing_m_s, c.pitch_m_s, mesh=mesh)


def direct_results(surface: ImpactSurface, contacts: Sequence[Contact],
                   workers: int = 1) -> list[BatImpact]:
    """bat_impact at each contact (in `workers` processes when more than 1)."""
    s = surface.spec
    jobs = [(s.bat, s.ball, s.mesh, c) for c in contacts]
    if workers <= 1:
        return [_direct(j) for j in jobs]
    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(_direct, jobs, chunksize=4))


def impulse_N_s(r: BatImpact) -> float:  # noqa: N802
    """The force history's impulse (N s), trapezoidal over its samples."""
    return float(np.sum(0.5 * (r.force_N[1:] + r.force_N[:-1]) * np.diff(r.t_s)))


@dataclass
class Worst:
    """Worst errors over the contacts, each as a fraction of its allowance (<= 1 passes),
    with the figure itself and where it happened."""

    hit: tuple[float, float, Contact | None] = (0.0, 0.0, None)  # (ratio, error m/s, at)
    impulse: tuple[float, float, Contact | None] = (0.0, 0.0, None)  # (ratio, relative, at)
    peak: tuple[float, float, Contact | None] = (0.0, 0.0, None)
    omega: tuple[float, float, Contact | None] = (0.0, 0.0, None)  # (ratio, rad/s, at)
    peak_median: float = 0.0  # median relative error of the peak force

    def update(self, name: str, ratio: float, value: float, at: Contact) -> None:
        """Keep (ratio, value, at) for `name` if it is the worst so far."""
        if ratio > getattr(self, name)[0]:
            setattr(self, name, (ratio, value, at))

    def lines(self) -> list[str]:
        """One line per figure, for a bench or a test's output."""
        def at(c: Contact | None) -> str:
            return "-" if c is None else (f"{c.location_m * 1e3:.1f} mm, swing "
                                          f"{c.swing_m_s:.2f}, pitch {c.pitch_m_s:.2f} m/s")
        return [
            f"hit speed   {self.hit[1]:+.4f} m/s ({self.hit[0]:.2f} of allowed) at "
            f"{at(self.hit[2])}",
            f"impulse     {100 * self.impulse[1]:.3f} % ({self.impulse[0]:.2f}) at "
            f"{at(self.impulse[2])}",
            f"peak force  {100 * self.peak[1]:.3f} % ({self.peak[0]:.2f}) at {at(self.peak[2])}"
            f", median {100 * self.peak_median:.3f} %",
            f"omega after {self.omega[1]:+.4f} rad/s ({self.omega[0]:.2f}) at "
            f"{at(self.omega[2])}",
        ]


def compare(surface: ImpactSurface, contacts: Iterable[Contact],
            direct: Iterable[BatImpact]) -> Worst:
    """The worst errors of the surface against the direct results at the contacts."""
    worst = Worst()
    peaks = []
    for c, d in zip(contacts, direct, strict=True):
        a = surface.impact(c.location_m, c.swing_m_s, c.pitch_m_s)
        if a is None:
            raise ValueError(f"contact {c} is outside the surface's domain")
        v_rel = surface.v_rel(c.location_m, c.swing_m_s, c.pitch_m_s)
        err = a.hit_speed_m_s - d.hit_speed_m_s
        allowed = max(HIT_REL * abs(d.hit_speed_m_s), U_REL_FLOOR * v_rel)
        worst.update("hit", abs(err) / allowed, err, c)
        rel = abs(impulse_N_s(a) / impulse_N_s(d) - 1.0)
        worst.update("impulse", rel / IMPULSE_REL, rel, c)
        rel = abs(a.peak_force_N / d.peak_force_N - 1.0)
        worst.update("peak", rel / PEAK_REL, rel, c)
        peaks.append(rel)
        err = a.omega_after_rad_s - d.omega_after_rad_s
        allowed = max(OMEGA_REL * abs(d.omega_before_rad_s - d.omega_after_rad_s), OMEGA_ABS)
        worst.update("omega", abs(err) / allowed, err, c)
    worst.peak_median = float(np.median(peaks)) if peaks else 0.0
    return worst
