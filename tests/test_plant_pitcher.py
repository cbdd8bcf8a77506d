"""Pitching machine: exit speed and wheel sag vs momentum, flight time and drop vs closed form."""

from __future__ import annotations

import numpy as np
import pytest

from machine.config.machine import load_machine
from machine.config.pitch import RPM
from machine.plant.flight import closed_form_drop, closed_form_time
from machine.plant.pitcher import Pitcher, closed_form_exit

MACHINE = load_machine().ideal()
PC = MACHINE.pitcher
RPMS = (1400.0, 2000.0, 2600.0, 3400.0)


def _throw(rpm: float) -> tuple[Pitcher, float]:
    p = Pitcher(PC, MACHINE.flight, np.random.default_rng(0), (rpm, rpm))
    arrive = p.release(5_000_000)
    p.advance_to(arrive + 30_000_000)
    return p, arrive


@pytest.mark.parametrize("rpm", RPMS)
def test_exit_speed_and_sag_match_momentum_balance(rpm: float) -> None:
    p, arrive = _throw(rpm)
    (ex,) = p.exits
    v, drop = closed_form_exit(PC, MACHINE.flight.mass_kg, rpm * RPM)
    transit = (ex.t_ns - arrive) * 1e-9
    # The closed form leaves out the motors: at most tau_max * transit / J of speed is
    # added back during the passage (0.1-0.4 rad/s here, a few % of the sag).
    motor = PC.motor_torque_nm * transit / PC.wheel_inertia_kgm2
    reff = (1 - PC.slip) * PC.wheel_radius_m
    assert ex.speed_mps == pytest.approx(v, abs=motor * reff + 0.01)
    for sag in ex.wheel_drop_rad_s:
        assert drop - motor <= sag <= drop + 1e-3
    assert ex.speed_mps < (1 - PC.slip) * PC.wheel_radius_m * rpm * RPM  # slower than R_eff w
    assert abs(ex.spin_rad_s) < 1e-9  # equal wheels: no spin


def test_exit_speed_rises_with_wheel_speed_and_spans_27_to_60() -> None:
    speeds = [_throw(r)[0].exits[0].speed_mps for r in RPMS]
    assert all(b > a for a, b in zip(speeds, speeds[1:], strict=False))
    assert speeds[0] < 27.0 and speeds[-1] > 60.0


def test_wheels_recover_their_speed_after_the_ball() -> None:
    p, arrive = _throw(2400.0)
    low = min(p.rpm)
    p.advance_to(arrive + 3_000_000_000)
    assert low < 2400.0 - 30.0  # the sag is real (closed form: ~44 rpm)
    assert p.rpm == pytest.approx((2400.0, 2400.0), abs=2.4)  # within 0.1 % after 3 s


@pytest.mark.parametrize("rpm", (1400.0, 3400.0))
def test_flight_time_and_drop_against_closed_form(rpm: float) -> None:
    p, _ = _throw(rpm)
    ex = p.exits[0]
    traj = p.launch(ex, 0.6, scatter=False)
    target = 0.07  # ball centre at contact with a ~66 mm barrel
    t_hit, state = traj.crossing(target)
    flight = (t_hit - ex.t_ns) * 1e-9
    k = MACHINE.flight.drag_k
    expect = closed_form_time(PC.exit_distance_m - target, ex.speed_mps, k)
    # Straight-line quadratic drag is exact but for the drag of the small vertical speed
    # (a relative 1e-7 here) and RK4 at 50 us; drag itself adds k*D/2 ~ 0.4 % to the time,
    # so 1e-5 separates "with drag" from "without".
    assert flight == pytest.approx(expect, rel=1e-5)
    assert flight > (PC.exit_distance_m - target) / ex.speed_mps * 1.003
    # the fall: g t^2 / 2, less the drag on the vertical speed (about k D / 3 ~ 0.3 %)
    assert -state[2] == pytest.approx(closed_form_drop(flight), rel=0.01)
    assert state[0] == pytest.approx(0.6, abs=1e-12)  # no side force without spin


def test_feed_jitter_is_seeded() -> None:
    cfg = load_machine().pitcher
    a = [Pitcher(cfg, MACHINE.flight, np.random.default_rng(7)).release(0) for _ in range(2)]
    b = Pitcher(cfg, MACHINE.flight, np.random.default_rng(8)).release(0)
    assert a[0] == a[1] != b
    assert abs(a[0] * 1e-9 - cfg.feed_latency_s) < 5 * cfg.feed_jitter_s + 2e-5
