"""The PLC's timing on the emulated machine: the ball meets the bat at the impact angle."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from machine.config.machine import load_machine
from machine.session.calibrate import calibrate, plc_config
from machine.session.session import Session, ShotPlan
from plc.sequence import Limits
from solver.ball import load_ball
from solver.bat import load_bat

MS = 1_000_000
BAT = load_bat("ash")
BALL = load_ball("traditional")


def true_error_ms(outcome, session) -> float:
    """Ball at the impact line minus bat at the impact angle, from the plant (ms).

    The ball's arrival is its pitched trajectory crossing the contact distance from the
    impact line (bat radius + ball radius); the bat's is the contact time less the angle
    it had turned past the impact angle, over its speed.
    """
    c = outcome.hit.contact
    y = session.rig.plant.contact_y_m(c.location_m)
    t_ball, _ = c.flight.trajectory.crossing(y)
    t_bat = c.t_ns - c.phi_rad / c.omega_rad_s * 1e9
    return (t_ball - t_bat) * 1e-6


def test_ideal_machine_times_the_ball_to_the_bat() -> None:
    # No noise, no jitter, no scatter: with the machine's own calibration the release the
    # PLC computes from the progress switch's timestamp puts the ball at the bat at the
    # impact angle. The calibration swings from a drive at rest and in thermal equilibrium;
    # a rod chamber just refilled is ~25 K warmer and makes the first swing ~1 ms quicker
    # (+0.98 ms with the default 0.1 s settle on the ideal machine, +1.3 ms on the second
    # shot, whose rod chamber the return has just refilled; the learning then takes it out:
    # +0.40, +0.13 ms on the next two). Settled as the calibration was
    # (12 s, five of the chamber's thermal time constants) the model gives +0.09 ms, inside
    # the 0.2 ms: 0.07 ms of it is the swing table's linear interpolation between
    # the calibrated pressures (1.75 and 2 bar), the pitch side is right to 2 us. (Until
    # this was traced the calibration counted the switch's 0.3 ms delay twice: -0.21 ms.)
    machine = load_machine().ideal()
    cfg = plc_config(calibrate(machine, BAT), machine, BAT)
    with Session(machine, BAT, BALL, cfg, seed=0, limits=Limits(settle_ns=12_000 * MS)) as s:
        o = s.shot(1, ShotPlan(700.0, 22.0, 27.0))
    assert o.as_dict()["valid"], o.as_dict()
    assert abs(true_error_ms(o, s)) < 0.2
    # ... and the PLC's own measurement (switches and gates) agrees with the truth.
    assert o.report["timing_error_ms"] == pytest.approx(true_error_ms(o, s), abs=0.2)


def test_correction_reduces_the_timing_error_over_a_session() -> None:
    # A feed that has worn 2 ms slower than when it was calibrated, with all the noise
    # on: the first shot is late by those 2 ms plus the ~1 ms of the freshly filled rod
    # chamber (above); the PLC takes 70 % of each measured error out of the next release,
    # so after ten shots the error is down to the noise (feed jitter 0.5 ms rms).
    machine = load_machine()
    cfg = plc_config(calibrate(machine, BAT), machine, BAT)
    worn = replace(machine, pitcher=replace(machine.pitcher,
                                            feed_latency_s=machine.pitcher.feed_latency_s + 2e-3))
    errors = []
    with Session(worn, BAT, BALL, cfg, seed=3) as s:
        for k in range(10):
            o = s.shot(k + 1, ShotPlan(700.0, 22.0, 27.0))
            errors.append(true_error_ms(o, s) if o.hit else math.nan)
    assert errors[0] == pytest.approx(3.0, abs=0.8)  # 2 ms + ~1 ms, and the jitter
    late = [abs(e) for e in errors[-3:]]
    assert max(late) < abs(errors[0]) and sum(late) / 3 < 0.8


def test_a_session_keeps_its_collector_settings_to_itself() -> None:
    # Inside, the young generation is GEN0_OBJECTS and what existed at entry is frozen;
    # after close, the collector's thresholds and freeze count are the caller's again.
    import gc

    from machine.session.session import GEN0_OBJECTS

    before = gc.get_threshold()
    frozen = gc.get_freeze_count()
    if frozen or not gc.isenabled():  # a session then leaves the collector alone, by design
        pytest.skip("another owner has frozen or disabled the collector in this process")
    machine = load_machine().ideal()
    cfg = plc_config(calibrate(machine, BAT), machine, BAT)
    with Session(machine, BAT, BALL, cfg, seed=0):
        assert gc.get_threshold()[0] == max(GEN0_OBJECTS, before[0])
        assert gc.get_threshold()[1:] == before[1:]
        assert gc.get_freeze_count() > frozen
    assert gc.get_threshold() == before
    assert gc.get_freeze_count() == frozen
