"""`batrig plc`: the controller standalone on a python-can bus, and its bad input."""

from __future__ import annotations

import uuid

from .cli_helpers import assert_user_error, run, run_json


def test_plc_runs_free_on_a_virtual_bus(capsys, tmp_path) -> None:
    cfg = tmp_path / "plc.toml"
    code, _, err = run(capsys, "machine", "calibrate", "--bat", "ash", "--write", str(cfg))
    assert code == 0, err
    data = run_json(capsys, "plc", "--interface", "virtual", "--channel",
                    f"cli-{uuid.uuid4()}", "--config", str(cfg), "--duration", "0.3")
    # 1 ms cycles with absolute deadlines for 0.3 s (those at 1 ... 299 ms): each scanned or,
    # after an overrun on a loaded machine, skipped and counted.
    assert data["scans"] + data["skipped"] == len(range(1, 300))
    assert data["state"] == "STOPPED" and data["bad_frames"] == 0


def test_unknown_interface(capsys) -> None:
    assert_user_error(*run(capsys, "plc", "--interface", "warp", "--channel", "x",
                           "--duration", "0.1"), "warp", "virtual")


def test_unreachable_bus(capsys) -> None:
    # No such SocketCAN device here (or no SocketCAN at all): one line, exit 2.
    assert_user_error(*run(capsys, "plc", "--interface", "socketcan", "--channel",
                           "vcan-none", "--duration", "0.1"), "vcan-none")


def test_bad_config(capsys, tmp_path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('format = "batrig-plc-config"\nversion = 1\n')
    assert_user_error(*run(capsys, "plc", "--interface", "virtual", "--channel", "x",
                           "--config", str(bad)), "bad.toml", "pivot_mm")
