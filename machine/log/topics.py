"""The batrig log's vocabulary: topics, schema names, metadata names and JSON schemas.

Every message is JSON (`json` encoding) under a JSON Schema (`jsonschema` encoding) of
`type: object`, so the Foxglove app shows it without a plugin. Time fields are
`{"sec", "nsec"}` objects of session time (log time = publish time = ns from the session
start); the bat's joint uses the well-known `foxglove.JointStates` and PLC messages
`foxglove.Log`. No message holds NaN: an absent value is an absent field (JSON has no NaN).

Decoded CAN signals: one topic per frame type, `/can/<FrameName>`, each DBC signal a
number field under its DBC name, its unit in the schema (`description`, and the custom
keyword `unit`) and in the channel's `units` metadata (a JSON object field -> unit).
"""

from __future__ import annotations

import json
from typing import Any

from cantools.database.can import Message

from plc.events import Level
from solver.errors import BatrigError

LOG_FORMAT = "batrig-log/1"  # MCAP header library string: fixed, so logs are reproducible
PROFILE = ""  # no MCAP profile: plain JSON channels

# Topics
CAN_FRAMES = "/can/frames"
CAN_PREFIX = "/can/"  # + frame name: decoded signals of one frame type
BAT_JOINT = "/bat/joint"
PLC_LOG = "/plc/log"
PLC_STATE = "/plc/state"
HOST_REQUEST = "/host/request"
HOST_REPORT = "/host/report"
SOLVER_IMPACT = "/solver/impact"

# Schema names (Foxglove recognises the foxglove.* ones by name)
LOG_SCHEMA = "foxglove.Log"
JOINT_STATES_SCHEMA = "foxglove.JointStates"
FRAME_SCHEMA = "batrig.CanFrame"
SIGNALS_SCHEMA_PREFIX = "batrig.can."  # + frame name
PLC_STATE_SCHEMA = "batrig.PlcState"
REQUEST_SCHEMA = "batrig.ShotRequest"
REPORT_SCHEMA = "batrig.ShotReport"
IMPACT_SCHEMA = "batrig.ImpactResult"

# Metadata records and channel metadata keys
SESSION_METADATA = "session"  # the session's configuration, written first
INTERRUPTED_METADATA = "interrupted"  # present only when the session did not end cleanly
RECOVERED_METADATA = "recovered"  # written last by `batrig log recover`: source, messages kept
UNITS_KEY = "units"  # channel metadata: JSON object, field name -> unit

# foxglove.Log levels, by name (plc.events.Level numbers them as foxglove.Log does)
DEBUG, INFO, WARNING, ERROR, FATAL = (Level.DEBUG, Level.INFO, Level.WARNING, Level.ERROR,
                                      Level.FATAL)

JSON_SCHEMA_ENCODING = "jsonschema"
JSON_ENCODING = "json"


class LogError(BatrigError, ValueError):
    """A log cannot be read or written: not an MCAP file, corrupt, unknown topic, no access."""


def _time(description: str) -> dict[str, Any]:
    return {
        "type": "object",
        "title": "time",
        "description": description,
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
        "required": ["sec", "nsec"],
    }


def _obj(title: str, description: str, properties: dict[str, Any],
         required: list[str], extra: bool = False) -> dict[str, Any]:
    schema: dict[str, Any] = {
        "title": title,
        "description": description,
        "type": "object",
        "properties": {"timestamp": _time("session time of the event")} | properties,
        "required": ["timestamp", *required],
    }
    if not extra:
        schema["additionalProperties"] = False
    return schema


_LEVELS = [(level.name, int(level)) for level in Level]

LOG_JSONSCHEMA: dict[str, Any] = _obj(LOG_SCHEMA, "A log message", {
    "level": {"title": "foxglove.LogLevel", "description": "Log level",
              "oneOf": [{"title": t, "const": v} for t, v in _LEVELS]},
    "message": {"type": "string", "description": "Log message"},
    "name": {"type": "string", "description": "Process or node name"},
    "file": {"type": "string", "description": "Filename"},
    "line": {"type": "integer", "minimum": 0, "description": "Line number in the file"},
}, ["level", "message", "name", "file", "line"], extra=True)

_JOINT = {
    "title": "foxglove.JointState",
    "description": "The state of a single joint (revolute or prismatic).",
    "type": "object",
    "properties": {
        "name": {"type": "string", "description": "Joint name"},
        "position": {"type": "number", "description": "Joint position, rad", "unit": "rad"},
        "velocity": {"type": "number", "description": "Joint velocity, rad/s",
                     "unit": "rad/s"},
        "acceleration": {"type": "number", "description": "Joint acceleration, rad/s^2",
                         "unit": "rad/s^2"},
        "effort": {"type": "number", "description": "Joint effort (torque), N.m",
                   "unit": "N.m"},
    },
    "required": ["name"],
}
JOINT_STATES_JSONSCHEMA: dict[str, Any] = _obj(
    JOINT_STATES_SCHEMA, "The state of a set of joints", {
    "joints": {"type": "array", "items": _JOINT, "description": "Joint states"},
}, ["joints"], extra=True)
JOINT_UNITS = {"bat.position": "rad", "bat.velocity": "rad/s", "bat.effort": "N.m"}

FRAME_JSONSCHEMA: dict[str, Any] = _obj(FRAME_SCHEMA, "One raw CAN frame as it was on the bus", {
    "id": {"type": "integer", "minimum": 0, "description": "arbitration identifier"},
    "extended": {"type": "boolean", "description": "29-bit identifier"},
    "dlc": {"type": "integer", "minimum": 0, "maximum": 64, "description": "data length"},
    "data": {"type": "string", "contentEncoding": "base64", "description": "payload bytes"},
    "sender": {"type": "string", "description": "node that sent the frame"},
    "name": {"type": "string", "description": "frame name in the DBC ('' if unknown)"},
}, ["id", "extended", "dlc", "data", "sender", "name"])

PLC_STATE_JSONSCHEMA: dict[str, Any] = _obj(PLC_STATE_SCHEMA, "PLC sequence state after a change", {
    "state": {"type": "string", "description": "sequence state"},
    "fault": {"type": "string", "description": "active fault ('' or NONE when none)"},
}, ["state", "fault"])

REQUEST_JSONSCHEMA: dict[str, Any] = _obj(REQUEST_SCHEMA, "A shot the host software asked for",
                               {}, [], extra=True)
REPORT_JSONSCHEMA: dict[str, Any] = _obj(REPORT_SCHEMA, "The PLC's report of one shot, as the host "
                              "collected it", {}, [], extra=True)

_SERIES = {"type": "array", "items": {"type": ["number", "null"]}}
IMPACT_JSONSCHEMA: dict[str, Any] = _obj(IMPACT_SCHEMA, "The solver's result for one impact", {
    "t_s": _SERIES | {"description": "time from first contact, s", "unit": "s"},
    "force_N": _SERIES | {"description": "contact force, N", "unit": "N"},
    "pivot_reaction_N": _SERIES | {"description": "reaction at the pivot, N", "unit": "N"},
}, ["t_s", "force_N", "pivot_reaction_N"], extra=True)


def signal_units(msg: Message) -> dict[str, str]:
    """Field name -> unit of a frame's decoded signals (signals without a unit left out)."""
    return {s.name: s.unit for s in msg.signals if s.unit}


def signals_schema(msg: Message) -> dict[str, Any]:
    """JSON Schema of the decoded-signals message of one DBC frame."""
    props: dict[str, Any] = {}
    for s in msg.signals:
        text = s.comment or s.name
        if s.choices:
            text += " (" + ", ".join(f"{int(k)} = {v}" for k, v in s.choices.items()) + ")"
        # cantools keeps integer scale and offset integer: such a signal decodes to ints
        integral = not s.is_float and isinstance(s.scale, int) and isinstance(s.offset, int)
        prop: dict[str, Any] = {"type": "integer" if integral else "number"}
        if s.unit:
            prop["unit"] = s.unit
            text += f" [{s.unit}]"
        prop["description"] = text
        props[s.name] = prop
    sender = msg.senders[0] if msg.senders else "?"
    return _obj(SIGNALS_SCHEMA_PREFIX + msg.name,
                f"{msg.name} (0x{msg.frame_id:03X}) from {sender}: {msg.comment or ''}".strip(),
                props, [s.name for s in msg.signals])


def schema_bytes(schema: dict[str, Any]) -> bytes:
    """A schema as the bytes stored in the log (sorted keys: reproducible)."""
    return json.dumps(schema, sort_keys=True, separators=(",", ":")).encode()


def media_type(name: str) -> str:
    """Media type of an attachment from its file name."""
    suffix = name.rsplit(".", 1)[-1].lower() if "." in name else ""
    return {"toml": "application/toml", "json": "application/json",
            "dbc": "text/plain", "txt": "text/plain"}.get(suffix, "application/octet-stream")
