"""The grid syntax of docs/design.md (`START:STOP:STEP`, comma lists) for --locations, --walls."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from machine.studies.errors import StudyError
from machine.studies.grid import parse_grid, parse_locations, parse_walls


def test_range_includes_stop_when_a_step_lands_on_it() -> None:
    assert parse_grid("450:800:10", "--locations")[-1] == 800.0
    assert len(parse_grid("450:800:10", "--locations")) == 36
    # 0.1 steps accumulate round-off; the stop is still included and exact to 1e-9.
    assert parse_grid("2:4:0.1", "--walls")[-1] == 4.0
    assert parse_grid("450:800:100", "--locations") == (450.0, 550.0, 650.0, 750.0)


def test_comma_list_and_single_value() -> None:
    assert parse_grid("700", "--locations") == (700.0,)
    assert parse_locations("800,500,650") == (500.0, 650.0, 800.0)  # sorted for the sweeps


@pytest.mark.parametrize("text", ["", "a", "450:800", "450:800:0", "800:450:10", "1:2:3:4",
                                  "450:nan:10", "500,,600", "inf"])
def test_bad_grids_are_one_clear_error(text: str) -> None:
    with pytest.raises(StudyError, match="START:STOP:STEP"):
        parse_grid(text, "--locations")


def test_limits() -> None:
    with pytest.raises(StudyError, match="off the hitting surface"):
        parse_locations("200:800:50")
    with pytest.raises(StudyError, match="860"):
        parse_locations("700,860")
    with pytest.raises(StudyError, match="repeats"):
        parse_locations("700,700")
    with pytest.raises(StudyError, match="more than"):
        parse_grid("0:100000:0.01", "--locations")
    with pytest.raises(StudyError, match="walls > 0"):
        parse_walls("0:3:1")


@given(start=st.integers(250, 700), count=st.integers(1, 40), step=st.sampled_from([1, 2.5, 10]))
def test_range_is_evenly_spaced(start: int, count: int, step: float) -> None:
    stop = start + (count - 1) * step
    values = parse_grid(f"{start}:{stop}:{step}", "--locations")
    assert len(values) == count
    assert values[0] == start and values[-1] == pytest.approx(stop, abs=1e-9)
