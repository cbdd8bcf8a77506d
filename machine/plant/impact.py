"""Where the ball meets the swinging bat in the plant, and the solver's answer fed back.

The world frame is the flight's (machine/plant/flight.py): origin on the pivot axis in the swing
plane, X along the bat at the impact angle, Y toward the pitcher, Z up. The bat at angle
theta from home lies along (cos phi, sin phi), phi = theta - impact angle; its barrel moves
toward +Y. The ball touches it when its centre's distance from the bat's axis falls to
the bat's local radius plus the ball's radius. The solver then takes the normal components
(the paper's impacts are normal; a timing error makes the real one slightly oblique and
the tangential velocity is kept, frictionless).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.ball import Ball
from solver.bat import Bat
from solver.batimpact import GRIP_END_M, BatImpact, bat_impact
from solver.batmodal import swing_omega

from . import drive_kernel as k
from .impactprovider import ImpactProvider
from .plant import Flight, Plant, PlantChunk

NEAR_RAD = 0.6  # only look for contact within this of the impact angle


@dataclass(frozen=True)
class Contact:
    """First contact: time (ns), bat angle offset phi (rad), where along the bat, speeds."""

    t_ns: int
    phi_rad: float
    location_m: float  # from the knob
    omega_rad_s: float
    ball_velocity: np.ndarray  # (3,) world frame, m/s
    normal: np.ndarray  # (3,) unit normal of the bat toward the pitcher
    flight: Flight

    def pitch_speed_m_s(self) -> float:
        """Ball speed toward the bat along its normal (m/s, >= 0)."""
        return max(0.0, -float(self.ball_velocity @ self.normal))


def find_contact(plant: Plant, chunk: PlantChunk, impact_rad: float) -> Contact | None:
    """The first ball-bat contact inside this chunk of the plant's motion, if any."""
    # the newest pitched ball the bat has not met yet (most steps there is none): a plain
    # loop, run every step, costs a third of next() over a generator
    for flight in reversed(plant.flights):
        if flight.kind == "pitch" and math.isinf(flight.until_ns):
            break
    else:
        return None
    if chunk.drive.t_ns.size == 0:
        return None
    t = chunk.drive.t_ns.astype(float)
    phi = chunk.drive.col(k.C_TH) - impact_rad
    near = np.abs(phi) < NEAR_RAD
    if not near.any():
        return None
    tr = flight.trajectory
    tt = t[near]
    inside = (tt >= tr.t0_ns) & (tt <= tr.end_ns)
    if not inside.any():
        return None
    tt = tt[inside]
    ph = phi[near][inside]
    ts = (tt - tr.t0_ns) * 1e-9
    x = np.interp(ts, tr.t_s, tr.state[:, 0])
    y = np.interp(ts, tr.t_s, tr.state[:, 1])
    along = x * np.cos(ph) + y * np.sin(ph)
    perp = -x * np.sin(ph) + y * np.cos(ph)
    bat = plant.bat
    on_bat = (along + bat.pivot_m > 0) & (along + bat.pivot_m < bat.length_m)
    r_bat = 0.5 * bat.diameter(np.clip(along + bat.pivot_m, 0.0, bat.length_m))
    gap = np.where(on_bat, perp - r_bat - plant.machine.flight.radius_m, np.inf)
    hit = np.flatnonzero(gap <= 0.0)
    if hit.size == 0:
        return None
    i = int(hit[0])
    t_c = float(tt[i])
    if i > 0 and np.isfinite(gap[i - 1]):
        f = gap[i - 1] / (gap[i - 1] - gap[i])
        t_c = float(tt[i - 1] + f * (tt[i] - tt[i - 1]))
    t_c_ns = int(round(t_c))
    phi_c = float(np.interp(t_c, t, phi))
    omega = float(np.interp(t_c, t, chunk.drive.col(k.C_W)))
    state = tr.at(t_c_ns)
    normal = np.array([-math.sin(phi_c), math.cos(phi_c), 0.0])
    loc = float(np.interp(t_c, tt, along)) + bat.pivot_m
    return Contact(t_c_ns, phi_c, loc, omega, state[3:6], normal, flight)


@dataclass(frozen=True)
class Hit:
    """A contact and the solver's result for it."""

    contact: Contact
    swing_speed_m_s: float
    pitch_speed_m_s: float
    result: BatImpact | None  # None: the ball met the bat where the solver does not apply
    hit_velocity: np.ndarray | None


def resolve_hit(plant: Plant, contact: Contact, ball: Ball, mesh: str,
                provider: ImpactProvider | None = None) -> Hit:
    """Run the solver (or `provider`, e.g. a surface) on a contact and feed its reaction and
    the hit ball back to the plant."""
    bat: Bat = plant.bat
    swing = contact.omega_rad_s / swing_omega(bat, 1.0)
    pitch = contact.pitch_speed_m_s()
    inside = GRIP_END_M <= contact.location_m < bat.length_m
    if not inside or (swing <= 0 and pitch <= 0):
        return Hit(contact, swing, pitch, None, None)
    grip = plant.machine.drive.grip
    if provider is None or grip is not None:
        # A response surface tabulates the rigid pin: in grips every contact is solved.
        result = bat_impact(bat, ball, contact.location_m, max(swing, 0.0), pitch, mesh=mesh,
                            grip=grip)
    else:
        result = provider.solve(bat, contact.location_m, max(swing, 0.0), pitch)
    arm = contact.location_m - bat.pivot_m
    dt_ns = plant.dt_ns
    first = int(np.argmax(result.force_N > 0))
    t_rel = result.t_s[first:] - result.t_s[first]
    grid = np.arange(0.0, t_rel[-1], dt_ns * 1e-9)
    force = np.interp(grid, t_rel, result.force_N[first:])
    torque = -force * arm  # the ball pushes the bat back against the swing
    v = contact.ball_velocity
    tangential = v - (v @ contact.normal) * contact.normal
    hit_velocity = tangential + result.hit_speed_m_s * contact.normal
    plant.apply_impact(contact.t_ns, dt_ns, torque, hit_velocity)
    return Hit(contact, swing, pitch, result, hit_velocity)
