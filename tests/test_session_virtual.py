"""A session on python-can's own `virtual` bus (every frame copied to every receiver)."""

from __future__ import annotations

from machine.config.machine import load_machine
from machine.session.calibrate import calibrate, plc_config
from machine.session.session import Session, ShotPlan
from solver.ball import load_ball
from solver.bat import load_bat

BAT, BALL = load_bat("ash"), load_ball("traditional")


def test_a_session_on_the_virtual_bus_runs_as_on_lockstep() -> None:
    # The host's controller reads every frame there (python-can's software filter stops a
    # recv(timeout=0) at the first frame it drops: with filters the host fell behind and
    # every shot after the first timed out with no report).
    machine = load_machine()
    cfg = plc_config(calibrate(machine, BAT), machine, BAT)
    with Session(machine, BAT, BALL, cfg, seed=0, interface="virtual") as s:
        outcomes = [s.shot(i + 1, ShotPlan(700.0, 22.0, 27.0)) for i in range(2)]
        assert s.host.bus.queue.qsize() == 0  # nothing left unread after a step
    assert [o.as_dict()["valid"] for o in outcomes] == [True, True]
    # a shot takes 5-7 s of machine time from request to report, as on lockstep
    assert all(o.as_dict()["duration_s"] < 8.0 for o in outcomes)
