"""Replay: a session's log drives the PLC again; its outputs match the recorded ones."""

from __future__ import annotations

import socket

import can
import pytest

from machine.log.read import iter_timed_frames
from machine.session.replay import _config, replay, replay_frames
from plc.fieldbus import database

from .cli_helpers import assert_user_error, run, run_json
from .test_session_log import run_session

DB = database()


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path, *_ = run_session(tmp_path_factory.mktemp("replay"), seed=2, locations=(700.0,))
    return path


def test_replay_of_a_session_matches_frame_by_frame(capsys, log) -> None:
    data = run_json(capsys, "replay", str(log))
    assert data["mismatches"] == 0 and data["frames_compared"] > 500


def test_a_changed_field_frame_is_caught(capsys, log) -> None:
    # Move the progress switch's edge 2 ms later: the PLC schedules the ball feed 2 ms
    # later, so its FeedCmd differs from the recorded one and the replay says where.
    cfg, state = _config(log)
    edge = DB.get_message_by_name("SwitchEdge")
    frames = []
    for t, m in iter_timed_frames(log):
        if m.arbitration_id == edge.frame_id:
            sig = edge.decode(bytes(m.data), decode_choices=False)
            if sig["Channel"] == 1 and sig["Level"] == 1:  # progress rising
                sig["EdgeTime_us"] += 2000
                m = can.Message(arbitration_id=m.arbitration_id, data=edge.encode(sig),
                                is_extended_id=False, timestamp=m.timestamp,
                                channel=m.channel)
        frames.append((t, m))
    result = replay_frames(cfg, state, frames)
    assert result.mismatches >= 1 and "FeedCmd" in result.first_mismatch
    assert "SWING" in result.first_mismatch or "FIRE" in result.first_mismatch


def test_replay_exit_status(capsys, tmp_path, log) -> None:
    code, _, _ = run(capsys, "replay", str(log))
    assert code == 0
    bad = tmp_path / "broken.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 40)
    assert_user_error(*run(capsys, "replay", str(bad)), "broken.mcap")
    assert_user_error(*run(capsys, "replay", str(tmp_path / "none.mcap")), "none.mcap")
    assert replay(log).mismatches == 0


def _listen(group: str, port: int, ready, stop, heard) -> None:
    """Count the frames on a UDP multicast group until stop is set (a separate process);
    put the count, or -1 if the bus could not be opened, on heard."""
    n, bus = -1, None
    try:
        bus = can.Bus(interface="udp_multicast", channel=group, port=port)
        # Room for bursts while this process waits for the CPU: 4 MiB asked, which the
        # kernel caps at net.core.rmem_max (a few hundred frames fit the 208 KiB default).
        with socket.fromfd(bus.fileno(), socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        n = 0
        ready.set()
        while not stop.is_set():
            if bus.recv(timeout=0.1) is not None:
                n += 1
        while bus.recv(timeout=0.3) is not None:  # what is still in the socket's buffer
            n += 1
    finally:
        if bus is not None:
            bus.shutdown()
        ready.set()
        heard.put(n)


def test_realtime_replay_paces_frames_onto_a_bus(capsys, log) -> None:
    # An external tool on the bus hears every recorded field and host frame, at the log's
    # pace: the playback lasts the log's span (gaps over 1 s skipped), within 10 %. The
    # tool is another process, as a real one is: a listening thread in this process shared
    # the GIL with the replay's sender and, with the host loaded, fell behind until the
    # socket's buffer overflowed (2.2 % of the frames lost twice).
    import multiprocessing
    import random

    from machine.log.read import iter_frames

    group = f"239.75.{random.randint(1, 250)}.{random.randint(1, 250)}"
    port = random.randint(44000, 44999)
    ctx = multiprocessing.get_context("spawn")
    ready, stop, heard = ctx.Event(), ctx.Event(), ctx.Queue()
    listener = ctx.Process(target=_listen, args=(group, port, ready, stop, heard),
                           daemon=True)
    listener.start()
    try:
        assert ready.wait(60), "the listening process did not start"
        data = run_json(capsys, "replay", str(log), "--realtime", "--interface",
                        "udp_multicast", "--channel", f"{group}:{port}")
    finally:
        stop.set()
        listener.join(30)
        if listener.is_alive():
            listener.kill()
    count = heard.get(timeout=5)
    assert count >= 0, "the listening process could not open the bus"
    expected = [m for m in iter_frames(log) if m.channel != "PLC"]
    assert data["frames_sent"] == len(expected)
    # UDP on loopback drops only what a receiver too slow to drain its buffer loses
    assert count >= 0.99 * len(expected)
    assert data["wall_s"] == pytest.approx(data["log_span_s"], rel=0.1)
