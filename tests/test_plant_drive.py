"""The pneumatic drive: calibration, energy balance, braking, overtravel, power vs Fig 10."""

from __future__ import annotations

import math

import numpy as np
import pytest

from machine.config.drive import BAR
from machine.config.machine import load_machine
from machine.plant import drive_kernel as k
from machine.plant.drive import Drive
from machine.plant.swing import constant_power_w, run_swing
from machine.session.calibrate import calibrate, pressure_for_speed
from solver.bat import load_bat
from solver.batmodal import swing_omega
from solver.errors import ModelError
from solver.inertia import mass_properties

MACHINE = load_machine()


def _bat(name: str) -> tuple[float, float]:
    bat = load_bat(name)
    return mass_properties(bat).moi_pivot_kgm2, 1.0 / swing_omega(bat, 1.0)


@pytest.fixture(scope="module")
def ash_calibration():
    return calibrate(MACHINE, load_bat("ash"))


def test_calibration_monotonic_and_covers_paper_speeds(ash_calibration) -> None:
    swings = ash_calibration.swings
    assert all(s.reached for s in swings)
    v = np.array([s.swing_speed_mps for s in swings])
    t = np.array([s.time_to_impact_s for s in swings])
    assert np.all(np.diff(v) > 0), v  # more pressure, faster swing
    assert np.all(np.diff(t) < 0), t  # and sooner at the impact angle
    # the paper's swing speeds (Section 5 and Fig 10): 13, 22 and 31 m/s
    assert v[0] < 13.0 and v[-1] > 31.0


def _trace_energy(trace, p: np.ndarray, upto: int) -> dict[str, float]:
    """Energy terms integrated from the recorded trace alone (trapezoid over sub-steps)."""
    rows = trace.rows[: upto + 1]
    t = trace.t_ns[: upto + 1] * 1e-9
    x, v, th, w = (rows[:, c] for c in (k.C_X, k.C_V, k.C_TH, k.C_W))
    f_air = rows[:, k.C_PA] * p[k.P_ACAP] - rows[:, k.C_PB] * p[k.P_AANN] - p[k.P_PATM] * p[
        k.P_AROD]
    r = p[k.P_RPIN]
    slip = v / r - w
    air = np.trapezoid(f_air * v, t)
    fric = np.trapezoid(rows[:, k.C_FFRIC] * v, t)
    stops = np.trapezoid(-rows[:, k.C_FSTOP] * v, t)
    damp = np.trapezoid(p[k.P_CT] * slip**2, t)
    kinetic = 0.5 * p[k.P_MUP] * v[-1] ** 2 + 0.5 * p[k.P_IDN] * w[-1] ** 2
    elastic = 0.5 * p[k.P_KT] * (x[-1] / r - th[-1]) ** 2
    cushion = x > p[k.P_STROKE] - p[k.P_LCUSH_B]
    # work the rod-side air does on the piston while the cushion traps it (< 0: absorbed)
    cushion_work = np.trapezoid(np.where(cushion, -rows[:, k.C_PB] * p[k.P_AANN] * v, 0.0), t)
    return {"air": air, "out": kinetic + elastic + fric + stops + damp, "kinetic": kinetic,
            "friction": fric, "cushion": cushion_work}


def test_energy_balance_to_impact_and_through_braking() -> None:
    moi, radius = _bat("aluminum")
    top = MACHINE.drive.supply.max_pa_g
    s = run_swing(MACHINE, moi, radius, top)
    drive = Drive(MACHINE.drive, moi, radius, top)
    hit = int(np.argmax(s.trace.col(k.C_TH) >= MACHINE.impact_rad))
    for upto in (hit, len(s.trace.t_ns) - 1):
        e = _trace_energy(s.trace, drive.p, upto)
        # The 2 %: air work = kinetic energy + friction + stop/cushion losses. The
        # trapezoid over 20 us sub-steps closes to ~1e-6 here, so 2 % is a loose bound
        # that still catches a force, area or sign error in the trace or the ODE.
        assert e["air"] == pytest.approx(e["out"], rel=0.02, abs=0.5)
    at_hit = _trace_energy(s.trace, drive.p, hit)
    assert at_hit["kinetic"] > 0.8 * at_hit["air"]  # most of the air's work is in the swing
    end = _trace_energy(s.trace, drive.p, len(s.trace.t_ns) - 1)
    assert end["cushion"] < 0.0  # the cushion absorbed energy as the bat stopped
    # the kernel's own ledger integrates with the RK4 stages: it closes to rounding
    assert abs(s.ledger_end.residual) < 1e-6 * s.ledger_impact.air_work


def test_brake_stops_bat_before_hard_stop_at_highest_pressure() -> None:
    moi, radius = _bat("aluminum")
    s = run_swing(MACHINE, moi, radius, MACHINE.drive.supply.max_pa_g, brake=True)
    assert s.braked and s.reached
    assert s.faults == ()
    assert s.stop_rad < MACHINE.drive.stop_rad
    assert np.max(s.trace.col(k.C_X)) < MACHINE.drive.cylinder.stroke_m  # never touched it


def test_no_brake_is_an_overtravel_fault() -> None:
    moi, radius = _bat("aluminum")
    s = run_swing(MACHINE, moi, radius, MACHINE.drive.supply.max_pa_g, brake=False)
    kinds = [f.kind for f in s.faults]
    assert "overtravel" in kinds
    fault = s.faults[kinds.index("overtravel")]
    assert fault.speed_mps > MACHINE.drive.overtravel_mps
    # it hit the stop at a good part of its impact speed: the cushion alone cannot stop it
    assert fault.speed_mps > 0.3 * s.swing_speed_mps


def test_power_of_a_31_mps_aluminum_swing_beside_fig10() -> None:
    s = pressure_for_speed(MACHINE, load_bat("aluminum"), 31.0)
    assert s.swing_speed_mps == pytest.approx(31.0, abs=0.02)
    pw = s.power
    assert pw is not None
    # Fig 10: 3.2 kW at constant power brings the 3 mm aluminum bat (0.254 kg m^2) to 31 m/s
    # in 180 deg. The closed form P = 2 omega E / (3 theta) gives 3.13 kW; the paper's 3.2
    # (two figures) and omega = 49 rad/s (rounded from 48.8) allow 3 %.
    assert pw.constant_power_w == pytest.approx(3200.0, rel=0.03)
    # No drive reaching E over theta can have a peak below the constant-power level: with
    # power capped at P, dE/dtheta = P / omega is largest when P is held at the cap.
    assert pw.peak_bat_w >= pw.constant_power_w
    # A pressure-fed cylinder is nearly a constant-torque drive: mean/P_cp = 3/4 and
    # peak/P_cp = 3/2 for constant torque. Valve fill at the start lowers the mean; the
    # valve's flow limit at speed lowers the peak.
    assert 0.5 < pw.mean_bat_w / pw.constant_power_w < 0.75
    assert 1.0 <= pw.peak_bat_w / pw.constant_power_w < 1.5


def test_constant_power_closed_form() -> None:
    # E = P t and theta = (2/3) omega t: P = 2 omega E / (3 theta); the paper's numbers
    omega = 31.0 / 0.635
    energy = 0.5 * 0.254 * omega**2
    assert constant_power_w(energy, omega, math.pi) == pytest.approx(3134.0, abs=2.0)


def test_switch_timing_fits_every_swing_and_pitch(ash_calibration) -> None:
    lead = MACHINE.calibration.command_lead_s
    delay = MACHINE.device("proximity_switch", "progress").delay_s
    worst_feed = max(p.feed_to_impact_s for p in ash_calibration.pitches)
    for s in ash_calibration.swings:
        # the PLC releases the ball (switch_to_impact - feed_to_impact) after the flag's
        # crossing, one switching delay before it sees the edge, and needs the command lead
        # after the edge to schedule the feed
        assert s.switch_to_impact_s - delay - worst_feed >= lead, s.pressure_pa_g / BAR
    assert ash_calibration.release_margin_s > 0.0


def test_impact_torque_hook_changes_bat_momentum() -> None:
    moi, radius = _bat("ash")
    d = Drive(MACHINE.drive, moi, radius, 4e5)
    d.command_valve("extend", 0)
    d.advance_to(120_000_000)
    i_dn = d.p[k.P_IDN]
    before = i_dn * d.omega_rad_s + d.p[k.P_MUP] * d.p[k.P_RPIN] * d.y[k.Y_V]
    impulse = -12.0  # N m s over 1 ms, an off-sweet-spot reaction (~12 kN m peak)
    d.apply_torque(d.t_ns, 50_000, np.full(20, impulse / 1e-3))
    t0 = d.t_ns
    d.advance_to(t0 + 1_000_000)
    after = i_dn * d.omega_rad_s + d.p[k.P_MUP] * d.p[k.P_RPIN] * d.y[k.Y_V]
    # the drive adds at most ~400 N m x 1 ms = 0.4 N m s while the pulse acts
    assert after - before == pytest.approx(impulse, abs=0.5)
    assert d.ledger().external_work < 0.0


def test_pressure_above_regulator_maximum_refused() -> None:
    moi, radius = _bat("ash")
    with pytest.raises(ModelError, match="outside the regulator's range 0..8 bar"):
        Drive(MACHINE.drive, moi, radius, 9e5)
    with pytest.raises(ModelError, match="above what the drive reaches"):
        pressure_for_speed(MACHINE, load_bat("ash"), 45.0)


@pytest.mark.parametrize("above_pa", [0.0, 1e3, 0.2e5, 20e5])
def test_regulator_without_fill_gives_the_bits_of_fill_times_flow(above_pa: float) -> None:
    # deriv leaves the fill flow out when the reservoir is at or above the setpoint (fill
    # 0): its line inflow and the reservoir's pressure rate must be those of 0 * flow, the
    # zero's sign too, with the reservoir below and above the line's pressure (20 bar)
    from machine.plant.iso6358 import flow

    moi, radius = _bat("ash")
    d = Drive(MACHINE.drive, moi, radius, 3 * BAR, 20_000)
    p_set = d.p_set
    y = d.y.copy()
    y[k.Y_PR] = p_set + above_pa
    dy = np.empty(k.N_DERIV)
    k.deriv(y, d.p, 0.0, 0.0, p_set, dy)
    p, pr, tamb = d.p, y[k.Y_PR], d.p[k.P_TAMB]
    fill = min(max((p_set - pr) / p[k.P_BAND], 0.0), 1.0)
    assert fill == 0.0
    want = fill * flow.py_func(p[k.P_CREG], p[k.P_BREG], p[k.P_BLAM], p[k.P_PLINE], tamb, pr,
                               tamb)
    got = dy[k.Y_M_LINE]
    assert got == want and math.copysign(1.0, got) == math.copysign(1.0, want)
    assert (pr > p[k.P_PLINE]) == (math.copysign(1.0, got) < 0)  # both signs are met
