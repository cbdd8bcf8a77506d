"""The pitching machine, ball flight and positioner parameters (SI), from the machine TOML."""

from __future__ import annotations

import math
from dataclasses import dataclass

from solver.ball import load_ball

from ..units import RPM
from .fields import ModelError, Section


@dataclass(frozen=True)
class PitcherConfig:
    """Two counter-rotating wheels with speed-controlled motors and a ball feed."""

    wheel_radius_m: float
    wheel_inertia_kgm2: float
    slip: float
    gap_m: float
    traction_n: float
    traction_speed_m_s: float
    motor_torque_nm: float
    kp: float  # N m per rad/s
    ki: float  # N m per rad
    drag_nm_s: float
    max_rad_s: float
    feed_latency_s: float
    feed_jitter_s: float
    feed_speed_m_s: float
    exit_distance_m: float
    exit_height_m: float
    elevation_rad: float
    aim_sd_rad: float
    speed_sd: float


@dataclass(frozen=True)
class FlightConfig:
    """The ball in the air: mass (kg), radius (m), drag, air density, integration step (s)."""

    ball_name: str
    mass_kg: float
    radius_m: float
    drag_coefficient: float
    air_density: float
    step_s: float

    @property
    def drag_k(self) -> float:
        """Quadratic drag constant k (1/m): dv/dt = -k |v| v."""
        area = math.pi * self.radius_m**2
        return 0.5 * self.air_density * self.drag_coefficient * area / self.mass_kg


@dataclass(frozen=True)
class PositionerConfig:
    """Linear axis of the pitcher along the bat: travel (m from the knob), speed (m/s)."""

    min_m: float
    max_m: float
    home_m: float
    speed_m_s: float
    tolerance_m: float


def contact_length(radius_wheel: float, radius_ball: float, gap: float) -> float:
    """Path length (m) over which the undeformed ball overlaps both tyres."""
    reach = (radius_wheel + radius_ball) ** 2 - (radius_wheel + 0.5 * gap) ** 2
    return 2.0 * math.sqrt(max(reach, 0.0))


def pitcher_from_section(s: Section, ball_diameter_m: float) -> PitcherConfig:
    """Build the PitcherConfig from [pitcher]."""
    cfg = PitcherConfig(
        wheel_radius_m=s.num("wheel_radius_mm") * 1e-3,
        wheel_inertia_kgm2=s.num("wheel_inertia_kgm2"),
        slip=s.fraction("slip"),
        gap_m=s.num("gap_mm") * 1e-3,
        traction_n=s.num("traction_n"),
        traction_speed_m_s=s.num("traction_speed_mps"),
        motor_torque_nm=s.num("motor_torque_nm"),
        kp=s.num("kp_nm_per_rad_s"),
        ki=s.num("ki_nm_per_rad", strict=False),
        drag_nm_s=s.num("drag_nm_s", strict=False),
        max_rad_s=s.num("max_rpm") * RPM,
        feed_latency_s=s.num("feed_latency_ms") * 1e-3,
        feed_jitter_s=s.num("feed_jitter_ms", strict=False) * 1e-3,
        feed_speed_m_s=s.num("feed_speed_mps"),
        exit_distance_m=s.num("exit_distance_mm") * 1e-3,
        exit_height_m=s.num("exit_height_mm", minimum=None) * 1e-3,
        elevation_rad=math.radians(s.num("elevation_deg", minimum=-10.0, maximum=10.0)),
        aim_sd_rad=math.radians(s.num("aim_sd_deg", strict=False)),
        speed_sd=s.fraction("speed_sd"),
    )
    s.done()
    if cfg.gap_m >= ball_diameter_m:
        raise ModelError(
            f"{s.file} [{s.table}]: gap_mm = {cfg.gap_m * 1e3:g} must be smaller than the "
            f"ball's diameter {ball_diameter_m * 1e3:g} mm (the wheels must squeeze it)"
        )
    return cfg


def flight_from_section(s: Section) -> FlightConfig:
    """Build the FlightConfig from [flight]; the ball comes from the solver's catalogue."""
    ball = load_ball(s.text("ball", "traditional"))
    cfg = FlightConfig(
        ball_name=ball.name,
        mass_kg=ball.mass_kg,
        radius_m=ball.radius_m,
        drag_coefficient=s.num("drag_coefficient", strict=False, maximum=2.0),
        air_density=s.num("air_density_kg_m3", strict=False),
        step_s=s.num("step_ms", maximum=1.0) * 1e-3,
    )
    s.done()
    return cfg


def positioner_from_section(s: Section) -> PositionerConfig:
    """Build the PositionerConfig from [positioner]."""
    cfg = PositionerConfig(
        min_m=s.num("min_mm") * 1e-3,
        max_m=s.num("max_mm") * 1e-3,
        home_m=s.num("home_mm") * 1e-3,
        speed_m_s=s.num("speed_mm_s") * 1e-3,
        tolerance_m=s.num("tolerance_mm") * 1e-3,
    )
    s.done()
    if not cfg.min_m <= cfg.home_m <= cfg.max_m:
        raise ModelError(
            f"{s.file} [{s.table}]: home_mm = {cfg.home_m * 1e3:g} must lie in "
            f"min_mm..max_mm = {cfg.min_m * 1e3:g}..{cfg.max_m * 1e3:g}"
        )
    return cfg
