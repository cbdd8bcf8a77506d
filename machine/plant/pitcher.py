"""The two-wheel pitching machine as a plant: wheels, feed, the ball's passage and exit.

A released ball reaches the tyres one feed latency (plus seeded jitter) after the feed's
act time, passes between them on the integer-ns grid, and leaves with the speed the
squeezed tyres gave it; the flight (machine.plant.flight) starts at the exit plane.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from solver.errors import ModelError

from ..config.pitch import RPM, FlightConfig, PitcherConfig, contact_length
from . import pitcher_kernel as pk
from .flight import Trajectory, fly
from .substeps import step_offsets


@dataclass(frozen=True)
class Exit:
    """A ball leaving the wheels: time (ns, interpolated), speed (m/s), spin (rad/s, + back)."""

    t_ns: float
    speed_mps: float
    spin_rad_s: float
    wheel_drop_rad_s: tuple[float, float]  # each wheel's speed loss over the passage


@dataclass(frozen=True)
class PitcherChunk:
    """Trace of one advance: end times (ns) and one row per sub-step (pitcher_kernel.T_*)."""

    t_ns: np.ndarray
    rows: np.ndarray


def closed_form_exit(cfg: PitcherConfig, mass_kg: float, omega_rad_s: float) -> tuple[float, float]:
    """Exit speed (m/s) and each wheel's speed drop (rad/s) by momentum, for equal wheels.

    Each wheel gives the ball the impulse P on the arm R_eff: J (w0 - w1) = P R_eff, and
    m (v - v_in) = 2 P; the ball leaves rolling on the tyres, v = w1 R_eff. Motor torque and
    drag during the few-ms passage are neglected.
    """
    reff = (1.0 - cfg.slip) * cfg.wheel_radius_m
    kappa = mass_kg * reff**2 / (2.0 * cfg.wheel_inertia_kgm2)
    v = (reff * omega_rad_s + kappa * cfg.feed_speed_m_s) / (1.0 + kappa)
    drop = mass_kg * (v - cfg.feed_speed_m_s) * reff / (2.0 * cfg.wheel_inertia_kgm2)
    return v, drop


class Pitcher:
    """Wheels with speed control, a ball feed, and the ball from the feed to the exit."""

    def __init__(self, cfg: PitcherConfig, flight: FlightConfig, rng: np.random.Generator,
                 rpm: tuple[float, float] = (0.0, 0.0), dt_ns: int = 20_000) -> None:
        self.cfg = cfg
        self.flight = flight
        self.rng = rng
        self.dt_ns = dt_ns
        self.t_ns = 0
        self.p = np.zeros(pk.N_PARAM)
        self.p[pk.Q_J] = cfg.wheel_inertia_kgm2
        self.p[pk.Q_REFF] = (1.0 - cfg.slip) * cfg.wheel_radius_m
        self.p[pk.Q_FMAX], self.p[pk.Q_VS] = cfg.traction_n, cfg.traction_speed_m_s
        self.p[pk.Q_TMAX], self.p[pk.Q_KP], self.p[pk.Q_KI] = cfg.motor_torque_nm, cfg.kp, cfg.ki
        self.p[pk.Q_DRAG] = cfg.drag_nm_s
        self.p[pk.Q_LC] = contact_length(cfg.wheel_radius_m, flight.radius_m, cfg.gap_m)
        self.p[pk.Q_MB] = flight.mass_kg
        self.y = np.zeros(pk.N_STATE)
        self.enable = True
        self.set_rpm(*rpm)
        # start in steady state at the setpoints: the integrators hold the drag torque
        for w, i, ws in ((pk.S_W1, pk.S_I1, self.w_set[0]), (pk.S_W2, pk.S_I2, self.w_set[1])):
            self.y[w] = ws
            self.y[i] = cfg.drag_nm_s * ws / cfg.ki if cfg.ki > 0 else 0.0
        self._arrivals: list[int] = []  # grid times at which released balls reach the tyres
        self._in_contact = False
        self._entry_w = (0.0, 0.0)
        self.exits: deque[Exit] = deque(maxlen=256)  # the latest balls out (a session is long)
        self.exit_count = 0  # every ball out so far

    def set_rpm(self, upper: float, lower: float, enable: bool = True) -> None:
        """Wheel speed setpoints (rpm); refused above the drives' maximum."""
        top = self.cfg.max_rad_s / RPM
        for v in (upper, lower):
            if not (math.isfinite(v) and 0.0 <= v <= top):
                raise ModelError(f"wheel speed {v:g} rpm is outside 0..{top:g} rpm")
        self.w_set = (upper * RPM, lower * RPM)
        self.enable = enable

    @property
    def contact_length_m(self) -> float:
        """Path length of the ball between the tyres (m)."""
        return float(self.p[pk.Q_LC])

    @property
    def rpm(self) -> tuple[float, float]:
        """Wheel speeds now (rpm)."""
        return float(self.y[pk.S_W1] / RPM), float(self.y[pk.S_W2] / RPM)

    def release(self, at_ns: int, latency_s: float | None = None) -> int:
        """Open the feed gate at at_ns; returns the grid time the ball reaches the tyres."""
        lat = self.cfg.feed_latency_s if latency_s is None else latency_s
        if latency_s is None and self.cfg.feed_jitter_s > 0.0:
            lat += self.cfg.feed_jitter_s * float(self.rng.standard_normal())
        t = max(at_ns, self.t_ns) + round(max(lat, 0.0) * 1e9)
        t = -(-t // self.dt_ns) * self.dt_ns
        self._arrivals.append(t)
        self._arrivals.sort()
        return t

    @property
    def quiet(self) -> bool:
        """True when no ball is between the wheels or on its way to them: an advance is
        then one kernel call without a ball (what plant_kernel runs)."""
        return not self._in_contact and not self._arrivals

    def advance_to(self, t_ns: int) -> PitcherChunk:
        """Integrate to the last grid time <= t_ns; ball exits are appended to `exits`."""
        n = max(0, (t_ns - self.t_ns) // self.dt_ns)
        rows = np.empty((n, pk.N_TRACE))
        times = self.t_ns + step_offsets(n, self.dt_ns)
        dt = self.dt_ns * 1e-9
        i = 0
        if n and not self._in_contact and not self._arrivals:  # no ball: one call
            pk.advance(self.y, self.p, dt, n, self.w_set[0], self.w_set[1], self.enable, False,
                       rows)
            self.t_ns += n * self.dt_ns
            i = n
        while i < n:
            if not self._in_contact and self._arrivals and self._arrivals[0] <= self.t_ns:
                self._arrivals.pop(0)
                self._in_contact = True
                self.y[pk.S_U] = 0.0
                self.y[pk.S_VB] = self.cfg.feed_speed_m_s
                self._entry_w = (float(self.y[pk.S_W1]), float(self.y[pk.S_W2]))
            seg = n - i
            if not self._in_contact and self._arrivals:
                seg = min(seg, max(1, (self._arrivals[0] - self.t_ns) // self.dt_ns))
            out = rows[i:i + seg]
            step = pk.advance(self.y, self.p, dt, seg, self.w_set[0], self.w_set[1],
                              self.enable, self._in_contact, out)
            if step >= 0:  # the kernel carried on without the ball after it left
                self._exit(int(self.t_ns + (step + 1) * self.dt_ns), out[step])
            self.t_ns += seg * self.dt_ns
            i += seg
        return PitcherChunk(times, rows)

    def _exit(self, t_step_ns: int, row: np.ndarray) -> None:
        self._in_contact = False
        v = float(row[pk.T_VB])
        over = float(row[pk.T_U]) - self.contact_length_m  # travelled past the exit plane
        t_exit = t_step_ns - over / v * 1e9
        w1, w2 = float(row[pk.T_W1]), float(row[pk.T_W2])
        # a faster lower wheel drives the ball's underside harder: backspin
        spin = (w2 - w1) * self.p[pk.Q_REFF] / self.flight.radius_m * 0.5
        self.exits.append(Exit(t_exit, v, spin, (self._entry_w[0] - w1, self._entry_w[1] - w2)))
        self.exit_count += 1

    def launch(self, ex: Exit, aim_x_m: float, scatter: bool = True) -> Trajectory:
        """The flight of a ball that left the wheels, aimed at X = aim_x_m (from the pivot)."""
        c = self.cfg
        speed, el, az = ex.speed_mps, c.elevation_rad, 0.0
        if scatter:
            speed *= 1.0 + c.speed_sd * float(self.rng.standard_normal())
            el += c.aim_sd_rad * float(self.rng.standard_normal())
            az = c.aim_sd_rad * float(self.rng.standard_normal())
        vel = speed * np.array([math.sin(az) * math.cos(el), -math.cos(az) * math.cos(el),
                                math.sin(el)])
        pos = np.array([aim_x_m, c.exit_distance_m, c.exit_height_m])
        return fly(ex.t_ns, pos, vel, self.flight.drag_k, self.flight.step_s)
