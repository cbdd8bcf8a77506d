"""One open-loop swing of the drive: fire, time the switches, brake, measure.

This is what `calibrate` runs per pressure, without devices or PLC: the valve opens at a
known act time, the progress and brake-zone switches are seen at their flags' angles plus
their switching delay, and the brake (valve reversal) acts at the brake-zone edge plus the
configured delay. Angles in rad from home, times in s from the valve's act time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config.devices import SwitchSpec
from ..config.machine import MachineConfig
from . import drive_kernel as k
from .drive import Drive, DriveChunk, Fault, Ledger

FIRE_NS = 5_000_000  # valve act time: 5 ms after the start, from rest
CHUNK_NS = 1_000_000


@dataclass(frozen=True)
class Power:
    """Mechanical power over the swing from rest to the impact angle (W, J, s)."""

    bat_energy_j: float  # kinetic energy of the bat alone at the impact angle
    duration_s: float  # from the first motion to the impact angle
    mean_bat_w: float  # bat energy / duration
    peak_bat_w: float  # max of I_bat * alpha * omega
    peak_shaft_w: float  # max of cell torque * omega (bat + fixture)
    peak_air_w: float  # max of net air force * piston speed
    constant_power_w: float  # constant power reaching the same speed over the same angle


@dataclass(frozen=True)
class SwingResult:
    """What one open-loop swing measured."""

    pressure_pa_g: float
    reached: bool  # the bat reached the impact angle
    swing_speed_mps: float  # at the impact angle (0 when not reached)
    time_to_impact_s: float  # valve act time to the impact angle
    # the progress flag's crossing (the switch's edge less its switching delay) to the
    # impact angle, as the PLC applies it (nan: no switch)
    switch_to_impact_s: float
    stop_rad: float  # largest angle reached
    braked: bool
    faults: tuple[Fault, ...]
    ledger_impact: Ledger  # at the end of the sub-step where the impact angle was passed
    ledger_end: Ledger
    power: Power | None
    trace: DriveChunk


def _crossing(t: np.ndarray, v: np.ndarray, level: float) -> float | None:
    """First time (ns, interpolated) at which v rises through level, or None."""
    idx = np.nonzero(v >= level)[0]
    if idx.size == 0:
        return None
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    f = (level - v[i - 1]) / (v[i] - v[i - 1])
    return float(t[i - 1] + f * (t[i] - t[i - 1]))


def _switch(machine: MachineConfig, channel: str) -> SwitchSpec | None:
    spec = machine.device("proximity_switch", channel)
    return spec if isinstance(spec, SwitchSpec) else None


def swing_power(trace: DriveChunk, t0_ns: int, t_impact_ns: float, bat_inertia: float,
                omega_impact: float, impact_rad: float, idn: float) -> Power:
    """Power figures of the acceleration from rest to the impact angle."""
    t = trace.t_ns
    moving = (t >= t0_ns) & (t <= t_impact_ns)
    w = trace.col(k.C_W)
    start = int(np.argmax(moving & (w > 1e-3)))  # first motion
    seg = slice(start, int(np.nonzero(moving)[0][-1]) + 1)
    alpha = trace.col(k.C_ALPHA)[seg]
    energy = 0.5 * bat_inertia * omega_impact**2
    duration = (t_impact_ns - t[start]) * 1e-9
    air = trace.col(k.C_FAIR)[seg] * trace.col(k.C_V)[seg]
    return Power(
        bat_energy_j=energy,
        duration_s=duration,
        mean_bat_w=energy / duration,
        peak_bat_w=float(np.max(bat_inertia * alpha * w[seg])),
        peak_shaft_w=float(np.max(idn * alpha * w[seg])),
        peak_air_w=float(np.max(air)),
        constant_power_w=constant_power_w(energy, omega_impact, impact_rad),
    )


def constant_power_w(energy_j: float, omega_rad_s: float, angle_rad: float) -> float:
    """Power (W) that, held constant from rest, gives energy_j at omega over angle_rad.

    E = P t and theta = (2/3) omega t for omega ~ sqrt(t), so P = 2 omega E / (3 theta).
    """
    return 2.0 * omega_rad_s * energy_j / (3.0 * angle_rad)


def run_swing(
    machine: MachineConfig,
    bat_inertia_kgm2: float,
    swing_radius_m: float,
    pressure_pa_g: float,
    *,
    brake: bool = True,
    brake_delay_s: float | None = None,
) -> SwingResult:
    """Fire the drive from home at a pressure (Pa gauge) and follow it until the bat stops."""
    cal = machine.calibration
    drive = Drive(machine.drive, bat_inertia_kgm2, swing_radius_m, pressure_pa_g)
    drive.command_valve("extend", FIRE_NS)
    prog, zone = _switch(machine, "progress"), _switch(machine, "brake_zone")
    brake_level = zone.start_rad if zone else machine.impact_rad
    brake_after = (zone.delay_s if zone else 0.0) + (
        cal.brake_delay_s if brake_delay_s is None else brake_delay_s
    )
    chunks: list[DriveChunk] = []
    t_prog = t_hit = None
    ledger_hit = None
    braked = False
    last_t, last_th = 0, drive.angle_rad
    limit = FIRE_NS + round((cal.swing_timeout_s + 1.0) * 1e9)
    while drive.t_ns < limit:
        c = drive.advance_to(drive.t_ns + CHUNK_NS)
        chunks.append(c)
        t = np.concatenate(([last_t], c.t_ns))
        th = np.concatenate(([last_th], c.col(k.C_TH)))
        last_t, last_th = int(c.t_ns[-1]), float(th[-1])
        if prog and t_prog is None:
            t_prog = _crossing(t, th, prog.start_rad)
        if t_hit is None:
            t_hit = _crossing(t, th, machine.impact_rad)
            if t_hit is not None:
                ledger_hit = drive.ledger()
        if brake and not braked:
            t_zone = _crossing(t, th, brake_level)
            if t_zone is not None:
                drive.command_valve("retract", round(t_zone + brake_after * 1e9))
                braked = True
        past_top = t_hit is not None or drive.angle_rad > 0.5 * machine.impact_rad
        if past_top and drive.omega_rad_s < 0.0:
            break  # the bat has stopped and turned back
    trace = DriveChunk(np.concatenate([c.t_ns for c in chunks]),
                       np.concatenate([c.rows for c in chunks]))
    reached = t_hit is not None
    omega = 0.0
    power = None
    if reached:
        omega = float(np.interp(t_hit, trace.t_ns, trace.col(k.C_W)))
        power = swing_power(trace, FIRE_NS, t_hit, bat_inertia_kgm2, omega, machine.impact_rad,
                            drive.p[k.P_IDN])
    switch_to = math.nan
    if reached and t_prog is not None and prog is not None:
        switch_to = (t_hit - t_prog) * 1e-9
    return SwingResult(
        pressure_pa_g=pressure_pa_g,
        reached=reached,
        swing_speed_mps=omega * swing_radius_m,
        time_to_impact_s=(t_hit - FIRE_NS) * 1e-9 if reached else math.nan,
        switch_to_impact_s=switch_to,
        stop_rad=float(np.max(trace.col(k.C_TH))),
        braked=braked,
        faults=tuple(drive.faults),
        ledger_impact=ledger_hit if ledger_hit is not None else drive.ledger(),
        ledger_end=drive.ledger(),
        power=power,
        trace=trace,
    )
