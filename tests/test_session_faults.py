"""Faults injected into a session: the PLC names each, leaves safe outputs, and the session
goes on with the next shot after a reset."""

from __future__ import annotations

import pytest

from machine.config.machine import load_machine
from machine.rig.faults import parse_fault
from machine.session.calibrate import calibrate, plc_config
from machine.session.session import Session, ShotPlan
from plc.events import Kind
from plc.faults import DESCRIPTIONS
from plc.sequence import Limits
from plc.states import State
from solver.ball import load_ball
from solver.bat import load_bat
from solver.errors import ModelError

from .cli_helpers import assert_user_error, run

BAT, BALL = load_bat("ash"), load_ball("traditional")
MACHINE = load_machine()
CFG = plc_config(calibrate(MACHINE, BAT), MACHINE, BAT)

# The first shot fires at ~2.5 s of session time (wheels and pressure from rest): each
# window below falls on it and is over before the next shot.
CASES = [
    ("estop@2.6-3", "ESTOP"),
    ("guard@2.6-3", "GUARD_OPEN"),
    ("silent:TACHO@2.6-3", "HEARTBEAT_LOST"),
    ("stuck:progress@0-4", "SWITCH_MISSING"),
    ("frozen:ANGLE@2.5-2.7", "ANGLE_FROZEN"),
    ("range:TORQUE@2.5-2.6", "SENSOR_RANGE"),
    ("hardstop@0-4", "OVERTRAVEL"),
    ("jam@2.5-2.7", "FEED_JAM"),
    ("supply@0.5-5", "PRESSURE_NOT_AT_SETPOINT"),
    ("chatter:impact_zone@0-4", "SWITCH_CHATTER"),
]


@pytest.mark.parametrize(("spec", "fault"), CASES, ids=[c[1] for c in CASES])
def test_fault_is_named_and_survived(spec, fault) -> None:
    limits = Limits(prepare_timeout_ns=3_000_000_000)  # supply loss: give up after 3 s
    with Session(MACHINE, BAT, BALL, CFG, seed=1, faults=[parse_fault(spec)],
                 limits=limits) as s:
        first = s.shot(1, ShotPlan(700.0, 22.0, 27.0))
        assert first.aborted == f"aborted: {fault}", (first.aborted, s.program.events[-4:])
        # The abort is a record that names its fault; its /plc/log line says what it means.
        abort = next(e for e in s.program.events
                     if e.kind is Kind.STATE and e.fields["dst"] is State.ABORTING)
        assert abort.fields["fault"].name == fault
        assert DESCRIPTIONS[abort.fields["fault"]] in abort.text
        # Safe outputs at the abort: valve centred, feed locked, wheels off, no pressure.
        sp = s.program._setpoints
        assert s.program.state is State.ABORTED
        assert sp["pressure"] == 0.0 and sp["rpm"] == 0.0 and sp["wheels"] == 0
        assert any(f.describe() in text for f in s.faults.faults for _, text in s.faults.notes)
        second = s.shot(2, ShotPlan(700.0, 22.0, 27.0))
    # The session goes on: the next shot after the reset runs to its report, with a hit.
    # Valid unless its timing misses: the drive refilled ~0.5 s before firing is ~1 ms
    # quicker than calibrated (a warm rod chamber), plus the feed's 0.5 ms rms jitter,
    # against the 2 ms window (over these ten cases +0.07 to +2.1 ms, one just outside);
    # the learning takes the bias out over the next shots (tests/test_session_timing.py).
    d = second.as_dict()
    assert not second.aborted and second.report is not None and d["hit_speed_mps"], d
    assert d["valid"] or (d["reason"] == "timing error too large"
                          and abs(d["timing_error_ms"]) < 2.0 + 3 * 0.5), d


def test_frame_loss_is_survived() -> None:
    # 2 % of all frames lost at random: shots stay measurable or fail with a named reason;
    # the PLC never learns a bogus correction from a mispaired gate edge.
    with Session(MACHINE, BAT, BALL, CFG, seed=4, faults=[parse_fault("loss=0.02")]) as s:
        outs = [s.shot(i + 1, ShotPlan(700.0, 22.0, 27.0)) for i in range(3)]
        assert abs(s.program.correction_ns) < 5_000_000
    assert any(o.as_dict()["valid"] for o in outs)
    assert all(o.as_dict()["reason"] for o in outs)


@pytest.mark.parametrize("bad", ["meteor", "silent", "silent:NOPE", "loss=2", "estop@5-4"])
def test_bad_fault_specs(bad) -> None:
    with pytest.raises(ModelError, match="--fault"):
        parse_fault(bad)


def test_bad_fault_on_the_command_line(capsys, tmp_path) -> None:
    assert_user_error(*run(capsys, "session", "--bat", "ash", "--ball", "traditional",
                           "--swing-speed", "22", "--pitch-speed", "27", "--locations", "700",
                           "--log", str(tmp_path), "--fault", "meteor@1"), "meteor")
    assert list(tmp_path.iterdir()) == []
