"""Test protocols a lab runs on the machine: a location sweep, and ASTM F2219-style BBCOR.

BBCOR for a pivoted bat (docs/physics.md §13): with the collision efficiency
e_A = (v_h - v_bat) / (v_p + v_bat), v_bat the bat's speed at the impact point (0 for
the stationary bat), and the recoil factor r = m Q^2 / I about the pivot (Q the impact
point's distance from the pivot), BBCOR = e_A (1 + r) + r.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from plc.states import Mode

from .session import Session, ShotOutcome, ShotPlan


@dataclass(frozen=True)
class Measured:
    """One shot's measured figures for BBCOR."""

    location_mm: float
    e_a: float
    bbcor: float
    hit_speed_mps: float


def measured_bbcor(session: Session, outcome: ShotOutcome) -> Measured | None:
    """e_A and BBCOR from a shot's measured speeds, or None if the shot is not valid."""
    d = outcome.as_dict()
    if not d["valid"] or d["hit_speed_mps"] is None:
        return None
    bat, ball = session.bat, session.ball
    loc = d["measured_location_mm"] or d["location_mm"]
    q = loc * 1e-3 - bat.pivot_m
    radius = session.cfg.sensing.swing_radius_mm * 1e-3
    v_bat = (d["swing_speed_mps"] or 0.0) * q / radius
    v_p = d["pitch_speed_mps"] or 0.0
    e_a = (d["hit_speed_mps"] - v_bat) / (v_p + v_bat)
    from solver.inertia import mass_properties

    r = ball.mass_kg * q**2 / mass_properties(bat).moi_pivot_kgm2
    return Measured(loc, e_a, e_a * (1 + r) + r, d["hit_speed_mps"])


def _mode(swing_mps: float) -> Mode:
    return Mode.PITCH_ONLY if swing_mps == 0 else Mode.AUTO


def sweep(session: Session, locations: list[float], shots_per_location: int, swing: float,
          pitch: float, progress: Callable[[ShotOutcome], None] | None = None
          ) -> list[ShotOutcome]:
    """Shots at every location of a grid, shots_per_location each."""
    out = []
    for loc in locations:
        for _ in range(shots_per_location):
            o = session.shot(len(out) + 1, ShotPlan(loc, swing, pitch), _mode(swing))
            out.append(o)
            if progress is not None:
                progress(o)
    return out


def certify(session: Session, locations: list[float], hits: int, swing: float, pitch: float,
            limit: float, progress: Callable[[ShotOutcome], None] | None = None,
            max_balls: int = 100) -> tuple[list[ShotOutcome], dict[str, Any]]:
    """Find the location of the highest BBCOR, then take `hits` valid hits there."""
    shots = sweep(session, locations, 1, swing, pitch, progress)
    scored = [(m.bbcor, o.plan.location_mm) for o in shots
              if (m := measured_bbcor(session, o)) is not None]
    if not scored:
        return shots, {"protocol": "certify", "error": "no valid shot in the search"}
    best = max(scored)[1]
    valid: list[Measured] = []
    while len(valid) < hits and len(shots) < max_balls:
        o = session.shot(len(shots) + 1, ShotPlan(best, swing, pitch), _mode(swing))
        shots.append(o)
        if progress is not None:
            progress(o)
        m = measured_bbcor(session, o)
        if m is not None:
            valid.append(m)

    def spread(xs: list[float]) -> float:
        return statistics.stdev(xs) if len(xs) > 1 else 0.0

    bb = [m.bbcor for m in valid]
    summary = {
        "protocol": "certify",
        "location_mm": best,
        "valid_hits": len(valid),
        "balls_used": session.host.balls_used,
        "hit_speed_mps": {"mean": statistics.fmean(m.hit_speed_mps for m in valid) if valid
                          else None, "sd": spread([m.hit_speed_mps for m in valid])},
        "e_a": {"mean": statistics.fmean(m.e_a for m in valid) if valid else None,
                "sd": spread([m.e_a for m in valid])},
        "bbcor": {"mean": statistics.fmean(bb) if bb else None, "sd": spread(bb)},
        "bbcor_limit": limit,
        "pass": bool(bb) and len(valid) >= hits and statistics.fmean(bb) <= limit,
    }
    return shots, summary
