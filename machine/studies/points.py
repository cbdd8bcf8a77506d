"""One solver evaluation of a study: the unit that is cached, hashed and sent to a worker.

An ImpactPoint is one ball-on-bat impact, a WallPoint one ball on the rigid load cell. Both
are frozen dataclasses of frozen dataclasses (the Bat and Ball themselves), so a worker gets
the whole model, not a name to look up, and the cache key covers every number in it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from solver.ball import Ball
from solver.bat import Bat
from solver.grip import Grip
from solver.pivotfilter import DEFAULT_CUTOFF_HZ


@dataclass(frozen=True)
class ImpactPoint:
    """A ball on the swinging bat: location m from the knob, speeds m/s, ball mesh level."""

    bat: Bat
    ball: Ball
    location_m: float
    swing_speed_m_s: float
    pitch_speed_m_s: float
    mesh: str
    grip: Grip | None = None  # None: the rigid pin
    reaction_cutoff_hz: float = DEFAULT_CUTOFF_HZ

    def describe(self) -> str:
        """One line naming the point, for progress and errors."""
        held = "" if self.grip is None else f", grips {self.grip.stiffness_N_m / 1e6:g} MN/m"
        return (f"{self.bat.name} / {self.ball.name} at {self.location_m * 1e3:g} mm, swing "
                f"{self.swing_speed_m_s:g} m/s, pitch {self.pitch_speed_m_s:g} m/s{held}")


@dataclass(frozen=True)
class WallPoint:
    """The ball fired at the rigid load cell at speed_m_s (Fig 2's set-up)."""

    ball: Ball
    speed_m_s: float
    mesh: str

    def describe(self) -> str:
        """One line naming the point, for progress and errors."""
        return f"{self.ball.name} ball on the load cell at {self.speed_m_s:g} m/s"


Point = ImpactPoint | WallPoint


@dataclass(frozen=True)
class Outcome:
    """What a study keeps of one evaluation: scalars (SI, keys carry units) and the force history.

    values: JSON-able scalars (float, or None where a quantity does not exist, e.g. the hoop
    frequency of a solid bat). t_s, force_N: (n,) float64, the contact force history.
    """

    values: dict[str, Any]
    t_s: np.ndarray
    force_N: np.ndarray  # noqa: N815

    def __getitem__(self, key: str) -> Any:
        return self.values[key]

    def same_as(self, other: Outcome) -> bool:
        """Bit-for-bit equality of every value and history."""
        return (self.values == other.values and np.array_equal(self.t_s, other.t_s)
                and np.array_equal(self.force_N, other.force_N))


def evaluate(point: Point) -> Outcome:
    """Run the solver for one point (deterministic: the same point gives the same bits)."""
    # Imported here: the process that sends points to workers (and hashes them) never runs
    # one, and so never loads numba, LLVM and the FE modules.
    from solver.batimpact import bat_impact
    from solver.wall import wall_impact

    if isinstance(point, WallPoint):
        w = wall_impact(point.ball, point.speed_m_s, mesh=point.mesh)
        values: dict[str, Any] = {
            "peak_force_N": w.peak_force_N,
            "contact_time_ms": w.contact_time_s * 1e3,
            "pulse_width_ms": w.pulse_width_s * 1e3,
            "cor": w.cor,
            "rebound_mps": w.rebound_m_s,
        }
        values.update({f"energy_{k}_J": v for k, v in w.energy.items()})
        return Outcome(_plain(values), np.array(w.t_s, dtype=float),
                       np.array(w.force_N, dtype=float))
    r = bat_impact(point.bat, point.ball, point.location_m, point.swing_speed_m_s,
                   point.pitch_speed_m_s, mesh=point.mesh, grip=point.grip,
                   reaction_cutoff_hz=point.reaction_cutoff_hz)
    d = r.as_dict()
    values = {k: d[k] for k in (
        "hit_speed_mps", "bat_omega_before_rad_s", "bat_omega_after_rad_s", "cor", "e_a",
        "peak_force_N", "contact_time_ms", "pivot_reaction_max_N", "peak_bending_stress_Pa",
        "peak_bending_stress_at_mm", "hoop_freq_hz", "pivot_reaction_filtered_max_N",
        "peak_core_bending_stress_Pa", "peak_core_bending_stress_at_mm")}
    values.update({f"energy_{k}": v for k, v in d["energy"].items()})
    values.update({f"response_{k}": v for k, v in d["response_energy"].items()})
    # The force history during contact only: the bat-response tail the solver appends is
    # zeros, and the pivot reaction is summarised by its maximum.
    n = len(r.force_N) - int(np.argmax(r.force_N[::-1] > 0))
    return Outcome(_plain(values), np.array(r.t_s[:n + 1]), np.array(r.force_N[:n + 1]))


def _plain(values: dict[str, Any]) -> dict[str, float | None]:
    """Python floats (not numpy scalars), so a fresh outcome equals its cached copy exactly."""
    return {k: None if v is None else float(v) for k, v in values.items()}
