"""One shot of the example controller on batrig's emulated machine, judged by its truth.

Run from the repository: `pytest examples/own_controller` (batrig's pytest plugin gives
the fixtures `batrig_machine` and `batrig_plc_config`).
"""

from __future__ import annotations

import math

import pytest
from controller import OneShotController, Phase, plan_shot

SWING_MPS, PITCH_MPS, LOCATION_MM = 22.0, 27.0, 650.0  # the positioner starts at 700 mm


def test_one_shot_hits_where_asked_and_brakes(batrig_machine, batrig_plc_config) -> None:
    m = batrig_machine
    plan = plan_shot(batrig_plc_config, SWING_MPS, PITCH_MPS, LOCATION_MM)
    ctl = OneShotController(m.bus, plan)
    m.on_scan(ctl.scan)  # the controller scans once after every 1 ms step of the machine
    # The wheels need ~5 s from rest: the shot, there and home again, ends well within 20 s.
    assert m.run_until(lambda: ctl.done, timeout_ms=20_000), ctl.phase
    assert ctl.phase is Phase.DONE, ctl.why

    hit = m.impact
    assert hit is not None and hit.hit_speed_mps is not None, "the ball never met the bat"
    # Aim: the ball's direction scatters 0.05 deg (sd) over the 1.2 m from the wheels,
    # 1 mm at the bat; the positioner stops within 0.5 mm. 5 mm is ~4.5 sd.
    assert hit.location_mm == pytest.approx(LOCATION_MM, abs=5.0)
    # Timing: batrig's own sequence calls a shot valid within 2 ms of the impact angle,
    # which at 22 m/s on the ash bat's 0.635 m swing radius is 4 deg of bat travel.
    window_deg = math.degrees(2e-3 * SWING_MPS / (plan.table["sensing"]["swing_radius_mm"] * 1e-3))
    assert abs(hit.bat_angle_deg - m.impact_deg) < window_deg
    # Speeds as asked: the regulator settles within 0.05 bar, ~0.26 m/s of swing at
    # 5.2 m/s per bar near 2 bar; the wheels within 1 %, 0.27 m/s of pitch (+ scatter).
    assert hit.swing_speed_mps == pytest.approx(SWING_MPS, abs=0.3)
    assert hit.pitch_speed_mps == pytest.approx(PITCH_MPS, abs=0.4)
    assert hit.hit_speed_mps > 0.0

    # Braked at the brake-zone switch, the bat turned before the hard stop, and is home.
    assert m.max_angle_deg < m.hard_stop_deg
    assert m.truth.bat_angle_deg < 2.5  # the home switch's flag ends at 2 deg (+0.5 deg)
    assert m.commands_refused == 0
