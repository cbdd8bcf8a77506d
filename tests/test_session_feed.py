"""The ball feed's magazine over a long session: the operator reloads it, or the PLC stops."""

from __future__ import annotations

import time
import uuid
from pathlib import Path

import can
import pytest

from machine.config.machine import load_machine
from machine.log.read import iter_messages, log_info
from machine.log.topics import PLC_LOG
from machine.session import realtime
from machine.session.calibrate import calibrate, plc_config
from machine.session.recorder import open_session_log
from machine.session.session import Session, ShotPlan
from solver.ball import load_ball
from solver.bat import load_bat

from .cli_helpers import run_json

BAT = load_bat("ash")
BALL = load_ball("traditional")
MAGAZINE = 2  # balls: a small magazine, so that three shots empty it


def _three_shots(tmp_path: Path, reload_feed: bool):
    machine = load_machine()
    cfg = plc_config(calibrate(machine, BAT), machine, BAT)
    meta = {"bat": "ash", "ball": "traditional", "machine": "default", "seed": "0"}
    rec = open_session_log(tmp_path, meta, BAT, BALL, machine, cfg)
    with rec, Session(machine, BAT, BALL, cfg, seed=0, on_frame=rec.can_frame,
                      reload_feed=reload_feed) as s:
        rec.attach_session(s)
        s.feed.capacity = s.feed.balls = MAGAZINE
        outcomes = []
        for i in range(3):
            outcomes.append(s.shot(i + 1, ShotPlan(700.0, 22.0, 27.0)))
            rec.shot(s, outcomes[-1])
        used, notes = s.host.balls_used, list(s.notes)
    return rec.path, outcomes, used, notes


def test_the_operator_reloads_an_empty_magazine(tmp_path: Path) -> None:
    path, outcomes, used, notes = _three_shots(tmp_path, reload_feed=True)
    assert [o.as_dict()["valid"] for o in outcomes] == [True, True, True]
    assert used == 3  # the balls count on across the reload
    assert [text for _, text in notes] == [f"operator: feed magazine reloaded ({MAGAZINE} balls)"]
    logged = [body for _, _, body in iter_messages(path, [PLC_LOG])
              if "magazine reloaded" in body["message"]]
    assert len(logged) == 1 and logged[0]["name"] == "operator"


def test_without_reload_the_plc_meets_the_empty_feed(tmp_path: Path) -> None:
    _, outcomes, used, notes = _three_shots(tmp_path, reload_feed=False)
    assert [o.as_dict()["valid"] for o in outcomes[:2]] == [True, True]
    assert outcomes[2].as_dict()["reason"] == "aborted: NO_BALL" and notes == [] and used == 2


def test_the_command_line_says_whether_the_operator_reloads(capsys, tmp_path: Path) -> None:
    data = run_json(capsys, "session", "--bat", "ash", "--ball", "traditional",
                    "--swing-speed", "22", "--pitch-speed", "27", "--locations", "700",
                    "--no-reload-feed", "--log", str(tmp_path), "--json")
    assert data["shots"][0]["valid"]
    assert log_info(Path(data["log_path"]))["config"]["reload_feed"] == "false"


@pytest.mark.parametrize("reload_feed", [True, False])
def test_the_hil_machine_refills_an_empty_magazine(monkeypatch, reload_feed: bool) -> None:
    # `batrig machine run`: no shot boundaries, so the operator refills the magazine as
    # soon as it is empty (here: empty from the start), unless told not to.
    class EmptyFeed(realtime.Rig):
        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **kwargs)
            self.feed.balls = 0

    monkeypatch.setattr(realtime, "Rig", EmptyFeed)
    bus = can.Bus(interface="virtual", channel=f"feed-{uuid.uuid4()}")
    try:
        stats = realtime.run_machine(load_machine(), BAT, BALL, bus, time.monotonic_ns(), 0.05,
                                     reload_feed=reload_feed)
    finally:
        bus.shutdown()
    assert stats.feed_reloads == (1 if reload_feed else 0)
