"""batrig logs in python-can's formats: the LogReader plugin and `batrig log to-can`."""

from __future__ import annotations

import can
import pytest

from machine.log.read import iter_frames

from .cli_helpers import assert_user_error, run, run_json
from .test_session_replay import log  # noqa: F401 - the session-log fixture


@pytest.mark.parametrize("suffix", [".asc", ".blf", ".log"])
def test_to_can_round_trip(capsys, tmp_path, log, suffix) -> None:  # noqa: F811
    out = tmp_path / f"frames{suffix}"
    code, _, err = run(capsys, "log", "to-can", str(log), str(out))
    assert code == 0, err
    mine = list(iter_frames(log))
    back = list(can.LogReader(str(out)))
    assert len(back) == len(mine)
    t0a, t0b = mine[0].timestamp, back[0].timestamp  # ASC counts from its first frame
    for a, b in zip(mine[:500], back[:500], strict=True):
        assert a.arbitration_id == b.arbitration_id and bytes(a.data) == bytes(b.data)
        # ASC keeps 6 decimals of a second, BLF and candump ns to us: 1 us.
        assert b.timestamp - t0b == pytest.approx(a.timestamp - t0a, abs=1e-6)



def test_to_can_json_counts_the_frames(capsys, tmp_path, log) -> None:  # noqa: F811
    out = tmp_path / "frames.blf"
    data = run_json(capsys, "log", "to-can", str(log), str(out))
    assert data == {"frames": len(list(iter_frames(log))), "out": str(out)}

def test_logreader_plugin_reads_mcap(log) -> None:  # noqa: F811
    frames = list(can.LogReader(str(log)))
    assert len(frames) == len(list(iter_frames(log))) and frames[0].channel


def test_to_can_bad_suffix(capsys, tmp_path, log) -> None:  # noqa: F811
    assert_user_error(*run(capsys, "log", "to-can", str(log), str(tmp_path / "x.csv")), ".csv")
