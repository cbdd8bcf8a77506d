"""A session stopped part-way still leaves a valid log with every completed shot."""

from __future__ import annotations

import os
import shutil
import signal
import sys
from pathlib import Path
from types import FrameType
from typing import Any

import pytest
from mcap.reader import make_reader

from machine.log import topics as lt
from machine.log import writer as mcaplog
from machine.log.read import iter_frames, log_info
from machine.log.sink import MessageSink
from machine.log.topics import LogError
from machine.log.writer import SessionLog
from solver.errors import ModelError
from tests.log_helpers import (
    ATTACHMENTS,
    METADATA,
    assert_consistent,
    frames,
    write_session,
    write_shot,
)

N = 200  # frames per shot


def _two_shots_then(path: Path, exc: BaseException) -> None:
    with pytest.raises(type(exc)), SessionLog(path, METADATA, ATTACHMENTS) as log:
        write_session(path, 2, N, log=log, close=False)
        write_shot(log, 2, N, 3, report=False)  # the shot in progress
        raise exc


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), RuntimeError("boom")])
def test_interrupted_session_keeps_its_shots(tmp_path: Path, exc: BaseException) -> None:
    path = tmp_path / "s.mcap"
    _two_shots_then(path, exc)
    assert path.exists() and not path.with_suffix(".mcap.part").exists()
    assert_consistent(path)
    info = log_info(path)
    assert info["shots"] == 2 and info["config"] == METADATA
    assert not info["complete"] and info["interrupted"] and not info["truncated"]
    assert info["interruption"]["reason"].startswith(type(exc).__name__)
    assert info["interruption"]["shots"] == "2"
    assert info["topics"][lt.CAN_FRAMES] == 3 * N  # the shot in progress is kept too
    with open(path, "rb") as f:
        lines = [m.data for _, ch, m in make_reader(f).iter_messages(topics=[lt.PLC_LOG])]
    assert b"session interrupted" in lines[-1]


def test_user_error_before_the_first_shot_leaves_no_file(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    with pytest.raises(ModelError), SessionLog(path, METADATA, ATTACHMENTS) as log:
        write_shot(log, 0, N, 1, report=False)
        raise ModelError("pitch speed 99 m/s is not allowed")
    assert list(tmp_path.iterdir()) == []


def test_user_error_after_a_shot_keeps_an_interrupted_log(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    _two_shots_then(path, ModelError("impact off the bat"))
    info = log_info(path)
    assert info["shots"] == 2 and info["interrupted"] and not info["complete"]


def test_discard_close_and_refusals(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    log = SessionLog(path, METADATA, {})
    assert log.part_path.exists() and not path.exists()
    log.discard()
    log.discard()
    log.close()  # after discard: nothing to do
    assert list(tmp_path.iterdir()) == []
    log = write_session(path, 1, 10)
    log.close()  # idempotent
    with pytest.raises(ValueError, match="closed"):
        log.can_frame(0, frames(1)[0].msg, "TORQUE")
    with pytest.raises(ValueError, match="closed"):
        log.flush()
    with pytest.raises(LogError, match="already exists"):
        SessionLog(path, METADATA, {})
    SessionLog(path, {"x": "y"}, {}, overwrite=True).close()
    assert log_info(path)["config"] == {"x": "y"}
    with pytest.raises(ValueError, match="strings"):
        SessionLog(tmp_path / "t.mcap", {"seed": 7}, {})  # type: ignore[dict-item]
    with pytest.raises(ValueError, match="bytes"):
        SessionLog(tmp_path / "t.mcap", {}, {"bat.toml": "text"})  # type: ignore[dict-item]
    assert not (tmp_path / "t.mcap.part").exists()


def test_unwritable_place_is_a_log_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(LogError, match="cannot write log"):
        SessionLog(blocker / "s.mcap", {}, {})


def test_killed_writer_leaves_a_part_file_with_the_flushed_shots(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    log = write_session(path, 2, N, close=False)
    write_shot(log, 2, N, 3, report=False)  # in memory only when the process dies
    killed = tmp_path / "killed.mcap.part"
    shutil.copy(log.part_path, killed)
    log.discard()
    info = log_info(killed)
    assert info["truncated"] and info["interrupted"] and not info["complete"]
    assert info["shots"] == 2 and info["config"] == METADATA
    assert info["topics"][lt.CAN_FRAMES] == 2 * N
    assert len(list(iter_frames(killed))) == 2 * N


def test_cut_files_keep_every_whole_chunk(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    write_session(path, 3, N)
    data = path.read_bytes()
    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    ends = [c.chunk_start_offset + c.chunk_length for c in chunks]
    cuts = {
        chunks[2].chunk_start_offset + chunks[2].chunk_length // 2: 2,  # inside the third chunk
        chunks[1].chunk_start_offset + 5: 1,  # inside the second chunk's record header
        ends[2] + 3: 3,  # just after the last chunk
        len(data) - 1: 3,  # one byte short of the end
    }
    for cut, shots in cuts.items():
        cut_path = tmp_path / f"cut{cut}.mcap"
        cut_path.write_bytes(data[:cut])
        info = log_info(cut_path)
        assert info["truncated"] and not info["complete"], cut
        assert info["shots"] == shots, cut
        assert len(list(iter_frames(cut_path))) == shots * N


class _CtrlC:
    """A tracer that raises KeyboardInterrupt the first time `line` (code name, line number)
    of the per-frame hot path runs in or after its `after`-th call (line None: only record).

    The hot path is what runs outside sigint_deferred(): SessionLog.can_frame (it keeps
    frames for a bulk write that is deferred) and MessageSink._add_fast (the other records).
    """

    codes = (MessageSink._add_fast.__code__, SessionLog.can_frame.__code__)

    def __init__(self, line: tuple[str, int] | None, after: int) -> None:
        self.line, self.after, self.calls, self.fired = line, after, 0, False
        self.seen: set[tuple[str, int]] = set()

    def __call__(self, frame: FrameType, event: str, _arg: Any) -> Any:
        if frame.f_code not in self.codes:
            return None
        self.calls += 1
        return self._local if self.calls >= self.after else None

    def _local(self, frame: FrameType, event: str, _arg: Any) -> Any:
        if event == "line":
            where = (frame.f_code.co_name, frame.f_lineno)
            self.seen.add(where)
            if where == self.line and not self.fired:
                self.fired = True
                raise KeyboardInterrupt
        return self._local


def _session_with(path: Path, tracer: _CtrlC) -> None:
    with SessionLog(path, METADATA, {}) as log:
        write_session(path, 1, 50, log=log, close=False)
        sys.settrace(tracer)
        try:
            write_shot(log, 1, 50, 2, report=False)
        finally:
            sys.settrace(None)


def test_ctrl_c_anywhere_in_the_hot_path_leaves_a_consistent_file(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(mcaplog, "CHUNK_SIZE", 6_000)  # chunks also end inside the hot path
    monkeypatch.setattr(mcaplog, "PENDING_FRAMES", 16)  # and bulk writes start from it
    probe = _CtrlC(None, 37)  # the lines run from the 37th call on
    _session_with(tmp_path / "probe.mcap", probe)
    assert len(probe.seen) >= 15  # every line of the hot path, the rare ones included
    for line in sorted(probe.seen):
        path = tmp_path / f"line{line}.mcap"
        tracer = _CtrlC(line, 37)
        with pytest.raises(KeyboardInterrupt):
            _session_with(path, tracer)
        assert tracer.fired, line
        assert_consistent(path)
        info = log_info(path)
        assert info["shots"] == 1 and info["interrupted"], line


def test_ctrl_c_during_flush_waits_for_the_chunk(tmp_path: Path) -> None:
    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        pytest.skip("SIGINT is handled elsewhere in this process")
    path = tmp_path / "s.mcap"
    with pytest.raises(KeyboardInterrupt), SessionLog(path, METADATA, {}) as log:
        write_shot(log, 0, N, 1, report=False)
        real = log._writer.flush

        def flush_with_ctrl_c() -> None:
            os.kill(os.getpid(), signal.SIGINT)
            real()

        log._writer.flush = flush_with_ctrl_c  # type: ignore[method-assign]
        log.flush()
    assert_consistent(path)
    assert log_info(path)["topics"][lt.CAN_FRAMES] == N
