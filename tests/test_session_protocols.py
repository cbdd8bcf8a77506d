"""The ASTM F2219-style certification protocol on a stationary bat (the standard's own
set-up), measured through the machine."""

from __future__ import annotations

import pytest

from .cli_helpers import run_json


def test_stationary_bat_certification(capsys, tmp_path) -> None:
    data = run_json(capsys, "session", "--bat", "ash", "--ball", "traditional",
                    "--swing-speed", "0", "--pitch-speed", "40", "--protocol", "certify",
                    "--locations", "650,700", "--hits", "2", "--log", str(tmp_path))
    summary = data["summary"]
    assert summary["valid_hits"] == 2 and summary["location_mm"] in (650.0, 700.0)
    # The NCAA's 0.500 limit sits "slightly higher than the best wood bats" at 61 m/s
    # (docs/physics.md §13); at 40 m/s the ball itself restitutes more, so a wood bat's
    # BBCOR lies around 0.45-0.60. e_A = (BBCOR - r) / (1 + r) with r ~ 0.2 at 700 mm.
    bb = summary["bbcor"]["mean"]
    assert 0.45 < bb < 0.60
    assert summary["pass"] == (bb <= 0.500)
    assert summary["balls_used"] == len(data["shots"])
    for shot in data["shots"]:
        # The rebound, measured by the gates, is the solver's within the drag to the gates.
        assert shot["hit_speed_mps"] == pytest.approx(shot["true_hit_speed_mps"], rel=0.02)
        assert shot["swing_speed_mps"] == 0.0
