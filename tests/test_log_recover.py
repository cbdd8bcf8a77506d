"""`batrig log recover`: a finished, valid MCAP rebuilt from a killed or damaged log."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from machine.log import topics as lt
from machine.log.read import iter_messages, iter_timed_frames, log_info
from machine.log.recover import recover
from plc.fieldbus import database

from .cli_helpers import assert_user_error, run, run_json
from .log_helpers import assert_consistent, wait_for_a_logged_shot, write_session, write_shot

DB = database()


def _seeking_read(path: Path) -> tuple[int, dict[int, str], int]:
    """(messages, channel id -> topic, message count of the statistics) by mcap's own
    seeking reader, which needs a summary and a footer."""
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        n = sum(1 for _ in reader.iter_messages())
        return n, {c.id: c.topic for c in summary.channels.values()}, \
            summary.statistics.message_count


def test_recover_a_session_killed_mid_shot(tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("batrig")
    log_dir = tmp_path / "killed-session"
    proc = subprocess.Popen(
        [str(exe), "session", "--bat", "ash", "--ball", "traditional", "--swing-speed", "22",
         "--pitch-speed", "27", "--locations", "650:750:25", "--log", str(log_dir), "--json"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    part = log_dir / "session-ash-seed0.mcap.part"
    try:
        wait_for_a_logged_shot(proc, part)
        assert proc.poll() is None, "the session ended before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert part.exists() and not (log_dir / "session-ash-seed0.mcap").exists()
    before = log_info(part)
    assert before["truncated"] and before["shots"] >= 1
    out = tmp_path / "recovered.mcap"
    meta = recover(part, out)
    assert int(meta["shots"]) == before["shots"] and meta["source"] == part.name
    # A valid, finished file: mcap's seeking reader and `log info` read it whole.
    n, topics, counted = _seeking_read(out)
    assert n == counted == int(meta["messages"])
    assert set(topics.values()) == set(before["topics"])
    info = log_info(out)
    assert info["shots"] == before["shots"] and not info["truncated"]
    assert info["damage"] is None and info["recovered"]["source"] == part.name
    assert info["recovered"]["messages"] == str(n) and not info["complete"]
    assert info["config"] == before["config"] and info["attachments"] == before["attachments"]
    assert_consistent(out)
    # Every message read from the killed file is there, in order, with its log time.
    old = list(iter_messages(part))
    new = list(iter_messages(out))
    assert new[:len(old)] == old
    frames = 0
    for _, msg in iter_timed_frames(out):
        DB.get_message_by_frame_id(msg.arbitration_id).decode(bytes(msg.data))
        frames += 1
    assert frames == info["topics"][lt.CAN_FRAMES] > 10_000
    reports = [b for t, _, b in new if t == lt.HOST_REPORT]
    assert [r["shot"] for r in reports] == list(range(1, before["shots"] + 1))
    # Deterministic: the same source gives the same bytes.
    again = tmp_path / "again.mcap"
    recover(part, again)
    assert again.read_bytes() == out.read_bytes()
    done = subprocess.run([str(exe), "log", "info", str(out), "--json"], capture_output=True,
                          text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["recovered"]["shots"] == str(before["shots"])


N = 100


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "s.mcap"
    write_session(path, 3, N)
    return path


def _chunks(path: Path) -> list:
    with open(path, "rb") as f:
        return list(make_reader(f).get_summary().chunk_indexes)


def test_a_part_file_becomes_a_finished_log(capsys: pytest.CaptureFixture[str],
                                           tmp_path: Path) -> None:
    log = write_session(tmp_path / "s.mcap", 2, N, close=False)
    write_shot(log, 2, N, 5, report=False)  # in memory only when the process dies
    killed = tmp_path / "killed.mcap.part"
    shutil.copy(log.part_path, killed)
    log.discard()
    out = tmp_path / "out.mcap"
    data = run_json(capsys, "log", "recover", str(killed), "-o", str(out))
    assert data["shots"] == "2" and data["source"] == "killed.mcap.part"
    assert data["source_finished"] == "false" and Path(data["out"]) == out
    info = run_json(capsys, "log", "info", str(out))
    assert info["shots"] == 2 and info["recovered"]["messages"] == data["messages"]
    assert info["topics"][lt.CAN_FRAMES] == 2 * N
    code, text, _ = run(capsys, "log", "info", str(out))
    assert code == 0 and "recovered from killed.mcap.part" in text
    assert not list(out.parent.glob(f".{out.stem}.*.part*"))


def test_a_half_written_chunk_gives_what_it_holds(tmp_path: Path) -> None:
    # Big shots: a chunk of several zstd blocks, so the first part of it decompresses.
    path = tmp_path / "big.mcap"
    write_session(path, 2, 3000)
    last = _chunks(path)[-1]
    cut = tmp_path / "cut.mcap.part"
    cut.write_bytes(path.read_bytes()[:last.chunk_start_offset + last.chunk_length // 2])
    meta = recover(cut, tmp_path / "out.mcap")
    whole = list(iter_messages(path))
    got = list(iter_messages(tmp_path / "out.mcap"))
    whole_chunks = sum(1 for _ in iter_messages(cut))  # what a reader of the cut file gets
    assert whole_chunks < len(got) < len(whole) and int(meta["messages"]) == len(got)
    assert got == whole[:len(got)]  # the same messages, times and bytes, in order
    assert "the file ends inside it" in meta["reason"]


def test_damaged_chunks_are_skipped_and_the_rest_kept(tmp_path: Path, finished: Path) -> None:
    data = finished.read_bytes()
    second = _chunks(finished)[1]
    flipped = bytearray(data)
    flipped[second.chunk_start_offset + second.chunk_length // 2] ^= 0x20
    src = tmp_path / "flipped.mcap"
    src.write_bytes(bytes(flipped))
    meta = recover(src, tmp_path / "a.mcap")
    assert meta["shots"] == "2" and f"at byte {second.chunk_start_offset}" in meta["reason"]
    assert log_info(tmp_path / "a.mcap")["shots"] == 2
    # A damaged length: the next chunk is found by its header.
    bad_length = bytearray(data)
    bad_length[second.chunk_start_offset + 7] ^= 0x01
    src.write_bytes(bytes(bad_length))
    meta = recover(src, tmp_path / "b.mcap", overwrite=False)
    assert int(meta["shots"]) >= 2
    reports = [b["shot_id"] for t, _, b in iter_messages(tmp_path / "b.mcap")
               if t == lt.HOST_REPORT]
    assert reports[0] == 0 and reports[-1] == 2


def test_recover_refusals(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                          finished: Path) -> None:
    out = tmp_path / "out.mcap"
    out.write_bytes(b"keep me")
    assert_user_error(*run(capsys, "log", "recover", str(finished), "-o", str(out)),
                      str(out), "exists")
    assert out.read_bytes() == b"keep me"
    assert run(capsys, "log", "recover", str(finished), "-o", str(out), "--overwrite")[0] == 0
    assert log_info(out)["recovered"]["reason"] == "nothing was wrong"
    assert_user_error(*run(capsys, "log", "recover", str(finished), "-o", str(finished)),
                      "must not be its source")
    text = tmp_path / "notes.txt"
    text.write_text("hello\n")
    assert_user_error(*run(capsys, "log", "recover", str(text), "-o", str(tmp_path / "x.mcap")),
                      "not an MCAP log")
    garbled = tmp_path / "zeros.mcap"
    garbled.write_bytes(finished.read_bytes()[:8] + bytes(64))
    assert_user_error(*run(capsys, "log", "recover", str(garbled), "-o",
                           str(tmp_path / "y.mcap")), "nothing to recover")
    assert_user_error(*run(capsys, "log", "recover", str(finished), "-o",
                           str(tmp_path / "no" / "dir" / "z.mcap")), "cannot write")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "out.mcap", "zeros.mcap"]
