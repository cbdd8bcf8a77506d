"""The real-time run's log: a writer process fed by the loop; finished, interrupted or discarded."""

from __future__ import annotations

import can
import pytest

from machine.log.read import iter_timed_frames, read_attachments
from machine.session.runlog import RunLog
from plc.fieldbus import database
from solver.errors import BatrigError


@pytest.fixture(scope="module")
def models():
    from machine.config.machine import load_machine
    from machine.session.calibrate import calibrate, plc_config
    from solver.ball import load_ball
    from solver.bat import load_bat

    m, bat, ball = load_machine(), load_bat("ash"), load_ball("traditional")
    return bat, ball, m, plc_config(calibrate(m, bat), m, bat)


META = {"bat": "ash", "ball": "traditional", "machine": "default", "seed": "0",
        "protocol": "realtime"}


def _frame(name: str, t_ns: int) -> can.Message:
    spec = database().get_message_by_name(name)
    return can.Message(arbitration_id=spec.frame_id, data=bytes(spec.length),
                       is_extended_id=False, timestamp=t_ns * 1e-9)


def test_frames_handed_over_out_of_order_are_logged_in_time_order(tmp_path, models) -> None:
    log = RunLog(tmp_path, META, *models)
    # The loop hands frames over as they come; a PLC frame read a step late carries an
    # earlier time than the machine's own frames of that step.
    log.frames([(2_000_000, _frame("AngleSamples", 2_000_000), "ANGLE")])
    log.frames([(1_000_000, _frame("ValveCmd", 1_000_000), "PLC"),
                (3_000_000, _frame("AngleSamples", 3_000_000), "ANGLE")])
    log.close()
    frames = list(iter_timed_frames(log.path, strict=True))
    assert [t for t, _ in frames] == [1_000_000, 2_000_000, 3_000_000]
    assert [m.channel for _, m in frames] == ["PLC", "ANGLE", "ANGLE"]
    # what a replay needs is attached
    assert "plc/config.toml" in read_attachments(log.path, strict=True)


def test_an_interrupted_run_leaves_a_finished_log_marked_so(tmp_path, models) -> None:
    log = RunLog(tmp_path, META, *models)
    log.frames([(1_000_000, _frame("AngleSamples", 1_000_000), "ANGLE")])
    log.close(interrupted=KeyboardInterrupt())
    assert log.path.exists() and not log.path.with_suffix(".mcap.part").exists()
    assert len(list(iter_timed_frames(log.path, strict=True))) == 1


def test_a_run_that_never_started_leaves_no_log(tmp_path, models) -> None:
    log = RunLog(tmp_path, META, *models)
    log.discard()
    assert list(tmp_path.iterdir()) == []


def test_a_log_that_cannot_be_opened_is_one_error(tmp_path, models) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(BatrigError):
        RunLog(blocker / "logs", META, *models)
