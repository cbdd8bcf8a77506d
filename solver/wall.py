"""The ball against a rigid load cell (the paper's Fig 2 set-up) or a free rigid mass."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .ball import Ball
from .ballfe import FEOptions, ImpactResult, impact
from .blas import single_threaded
from .errors import ModelError
from .target import free_mass, rigid_wall


@dataclass(frozen=True)
class WallResult:
    """One ball-on-wall impact; speeds in m/s, forces in N, times in s."""

    t_s: np.ndarray  # sample times of the force history
    force_N: np.ndarray  # noqa: N815 - contact force on the wall, >= 0
    peak_force_N: float  # noqa: N815
    contact_time_s: float  # first to last step with a nonzero force
    pulse_width_s: float  # time above 1 % of the peak force
    cor: float  # separation speed after / approach speed before
    rebound_m_s: float  # ball velocity after the impact, + away from the wall
    mass_velocity_m_s: float  # the free mass's velocity after (0 for the fixed wall)
    energy: dict[str, float]  # EnergyLedger.as_dict(), J
    impact: ImpactResult  # everything else


def _positive(name: str, value: object, unit: str) -> float:
    """A finite number > 0, or one clear ModelError line naming it."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ModelError(f"{name} {value!r} is not a number: use a finite {name} > 0 {unit}")
    if not math.isfinite(value) or value <= 0.0:
        raise ModelError(f"{name} {value!r} {unit} is not allowed: use a finite {name} > 0 {unit}")
    return float(value)


@single_threaded
def wall_impact(
    ball: Ball,
    speed_m_s: float,
    mass_kg: float | None = None,
    mesh: str = "default",
    options: FEOptions | None = None,
) -> WallResult:
    """Ball at speed_m_s onto a fixed rigid load cell (mass_kg None) or a free mass at rest.

    COR is the separation speed over the approach speed, (v_ball - v_mass) / speed with both
    velocities taken after the impact along the ball's rebound direction.
    """
    speed = _positive("impact speed", speed_m_s, "m/s")
    if mass_kg is None:
        target = rigid_wall()
    else:
        target = free_mass(_positive("wall mass", mass_kg, "kg"))
    result = impact(ball, speed, target, mesh=mesh, options=options)
    v_mass = float(target.phi @ result.qd_final) if target.n_modes else 0.0
    return WallResult(
        t_s=result.t_s,
        force_N=result.force_N,
        peak_force_N=result.peak_force_N,
        contact_time_s=result.contact_time_s,
        pulse_width_s=result.pulse_width_s,
        cor=(result.final_velocity_m_s - v_mass) / speed,
        rebound_m_s=result.final_velocity_m_s,
        mass_velocity_m_s=v_mass,
        energy=result.ledger.as_dict(),
        impact=result,
    )
