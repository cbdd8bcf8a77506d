"""The PLC's events: typed records whose text is the /plc/log line."""

from __future__ import annotations

import dataclasses

import pytest

from plc.events import Event, Kind, Level, refused, transition
from plc.faults import DESCRIPTIONS, Fault
from plc.states import State


def test_a_transition_carries_its_states_and_reads_as_before() -> None:
    e = transition(5, State.IDLE, State.STARTING, "shot 1 (auto)")
    assert (e.kind, e.t_ns, e.fields["dst"]) == (Kind.STATE, 5, State.STARTING)
    assert e.text == "IDLE -> STARTING: shot 1 (auto)" and e.level is Level.INFO
    assert transition(0, State.READY, State.FIRE).text == "READY -> FIRE"


def test_a_fault_transition_names_the_fault_and_says_what_it_means() -> None:
    e = transition(7, State.SWING, State.ABORTING, fault=Fault.GUARD_OPEN)
    assert e.text == f"SWING -> ABORTING: GUARD_OPEN ({DESCRIPTIONS[Fault.GUARD_OPEN]})"
    assert e.level is Level.ERROR and e.fields["fault"] is Fault.GUARD_OPEN
    # leaving ABORTING is logged at the same level as entering it
    assert transition(8, State.ABORTING, State.ABORTED, fault=Fault.GUARD_OPEN).level is Level.ERROR


def test_refusals_are_errors_with_what_and_why() -> None:
    e = refused(3, "start", "no shot requested")
    assert e.text == "start refused: no shot requested" and e.level is Level.ERROR
    assert (e.fields["what"], e.fields["why"]) == ("start", "no shot requested")


def test_each_kind_has_words() -> None:
    samples = {
        Kind.REQUEST: {"shot_id": 1, "swing_mps": 22.0, "pitch_mps": 27.0, "location_mm": 700.0},
        Kind.REPORT: {"shot_id": 1, "summary": "valid", "valid": True, "timing_error_ns": 0},
        Kind.ZERO: {"torque_nm": 5.0, "angle_offset_deg": 0.25},
        Kind.SPAN: {"torque_scale": 1.5},
        Kind.LATE_RELEASE: {"release_ns": 12},
    }
    texts = {k: Event(k, 0, f).text for k, f in samples.items()}
    assert texts[Kind.REQUEST] == "shot 1 requested: swing 22 m/s, pitch 27 m/s at 700 mm"
    assert texts[Kind.ZERO] == "zero: torque 5.00 N m, angle 0.250 deg"
    assert texts[Kind.LATE_RELEASE] == "release at 12 ns is too late: no ball"
    assert set(samples) | {Kind.STATE, Kind.REFUSED} == set(Kind)


def test_events_are_frozen() -> None:
    e = refused(0, "span", "no reference torque applied")
    with pytest.raises(dataclasses.FrozenInstanceError):
        e.t_ns = 1  # type: ignore[misc]
    with pytest.raises(TypeError):
        e.fields["why"] = "changed"  # type: ignore[index]


def test_levels_are_foxglove_log_levels() -> None:
    # foxglove.Log's LogLevel enum: UNKNOWN 0, DEBUG 1, INFO 2, WARNING 3, ERROR 4, FATAL 5
    assert [(lv.name, int(lv)) for lv in Level] == [
        ("UNKNOWN", 0), ("DEBUG", 1), ("INFO", 2), ("WARNING", 3), ("ERROR", 4), ("FATAL", 5)]
