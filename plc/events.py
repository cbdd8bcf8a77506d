"""What the PLC program reports having done: typed records, with words for people.

The sequence appends an `Event` for each state transition, refusal, shot request, shot
report, sensor calibration and late release. Readers take the fields (the state a
transition went to, the fault that tripped it); `text` is the line for the log and
`level` its severity, numbered as foxglove.Log's levels so the log writes it as it is.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import IntEnum, StrEnum
from types import MappingProxyType
from typing import Any

from .faults import DESCRIPTIONS, Fault
from .states import State


class Level(IntEnum):
    """Severity of a log line, numbered as foxglove.Log's `level` (0 unknown)."""

    UNKNOWN = 0
    DEBUG = 1
    INFO = 2
    WARNING = 3
    ERROR = 4
    FATAL = 5


class Kind(StrEnum):
    """What an event records; each kind has its own fields (see `Event`)."""

    STATE = "state"  # src, dst (State), why (str), fault (Fault, NONE unless it tripped)
    REFUSED = "refused"  # what (str), why (str): a command, request or mode not acted on
    REQUEST = "request"  # shot_id, swing_mps, pitch_mps, location_mm: a shot accepted
    REPORT = "report"  # shot_id, summary (str), valid (bool), timing_error_ns (int|None)
    ZERO = "zero"  # torque_nm (mean torque taken as zero), angle_offset_deg
    SPAN = "span"  # torque_scale
    LATE_RELEASE = "late_release"  # release_ns: the planned release had already passed


def _state_text(f: Mapping[str, Any]) -> str:
    fault = f.get("fault", Fault.NONE)
    why = f"{fault.name} ({DESCRIPTIONS[fault]})" if fault else f.get("why", "")
    return f"{f['src'].name} -> {f['dst'].name}" + (f": {why}" if why else "")


_TEXT: dict[Kind, Callable[[Mapping[str, Any]], str]] = {
    Kind.STATE: _state_text,
    Kind.REFUSED: lambda f: f"{f['what']} refused: {f['why']}",
    Kind.REQUEST: lambda f: (f"shot {f['shot_id']} requested: swing {f['swing_mps']:g} m/s, "
                             f"pitch {f['pitch_mps']:g} m/s at {f['location_mm']:g} mm"),
    Kind.REPORT: lambda f: f"shot {f['shot_id']} report: {f['summary']}",
    Kind.ZERO: lambda f: (f"zero: torque {f['torque_nm']:.2f} N m, "
                          f"angle {f['angle_offset_deg']:.3f} deg"),
    Kind.SPAN: lambda f: f"span: torque scale {f['torque_scale']:.4f}",
    Kind.LATE_RELEASE: lambda f: f"release at {f['release_ns']} ns is too late: no ball",
}


@dataclass(frozen=True, slots=True)
class Event:
    """One thing the program did at session time t_ns (ns), with its kind's fields."""

    kind: Kind
    t_ns: int
    fields: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "fields", MappingProxyType(dict(self.fields)))

    @property
    def text(self) -> str:
        """The event in words, as the /plc/log line."""
        return _TEXT[self.kind](self.fields)

    @property
    def level(self) -> Level:
        """ERROR for refusals and for entering or leaving ABORTING, INFO otherwise."""
        if self.kind is Kind.REFUSED:
            return Level.ERROR
        if self.kind is Kind.STATE and State.ABORTING in (self.fields["src"],
                                                          self.fields["dst"]):
            return Level.ERROR
        return Level.INFO


def transition(t_ns: int, src: State, dst: State, why: str = "",
               fault: Fault = Fault.NONE) -> Event:
    """A state transition at t_ns (ns); `fault` names the fault that caused it, if any."""
    return Event(Kind.STATE, t_ns, {"src": src, "dst": dst, "why": why, "fault": fault})


def refused(t_ns: int, what: str, why: str) -> Event:
    """Something the program was asked to do and did not, at t_ns (ns), and why."""
    return Event(Kind.REFUSED, t_ns, {"what": what, "why": why})
