"""Field-device entries of the machine TOML (`[[device]]`), as typed frozen dataclasses."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from plc.config import GATE_CHANNELS, SWITCH_CHANNELS

from .fields import ModelError, Section

ANALOG_KINDS = ("torque_cell", "potentiometer", "pressure", "tachometer")


@dataclass(frozen=True)
class AnalogSpec:
    """A sampled sensor: rate (Hz), amplifier bandwidth (Hz), rms noise (units), latency (s)."""

    kind: str
    sample_hz: float
    bandwidth_hz: float
    noise: float
    latency_s: float


@dataclass(frozen=True)
class StatusSpec:
    """An actuator or status node: status frame rate (Hz); balls for the feed."""

    kind: str
    status_hz: float
    balls: int = 0


@dataclass(frozen=True)
class SwitchSpec:
    """Inductive switch: its flag covers [start, end] (rad from home); hysteresis, delays (s)."""

    kind: str
    channel: str
    start_rad: float
    end_rad: float
    hysteresis_rad: float
    delay_s: float
    jitter_s: float


@dataclass(frozen=True)
class GateSpec:
    """Light gate: a plane across the ball path at distance (m) from the impact line."""

    kind: str
    channel: str
    distance_m: float
    response_s: float
    jitter_s: float


@dataclass(frozen=True)
class CurtainSpec:
    """Light curtain: plane at distance (m) from the impact line, beam pitch (m), latency (s)."""

    kind: str
    distance_m: float
    beam_pitch_m: float
    latency_s: float


DeviceSpec = AnalogSpec | StatusSpec | SwitchSpec | GateSpec | CurtainSpec


def _analog(s: Section, kind: str) -> AnalogSpec:
    rate = s.num("sample_hz")
    return AnalogSpec(
        kind=kind,
        sample_hz=rate,
        bandwidth_hz=s.num("bandwidth_hz", default=0.25 * rate),
        noise=s.num("noise", strict=False),
        latency_s=s.num("latency_ms", strict=False) * 1e-3,
    )


def _sampled(s: Section, kind: str) -> AnalogSpec:
    """A status sensor without an amplifier filter (regulator output, positioner encoder)."""
    return AnalogSpec(
        kind=kind,
        sample_hz=s.num("sample_hz"),
        bandwidth_hz=0.0,
        noise=s.num("noise", strict=False),
        latency_s=s.num("latency_ms", strict=False) * 1e-3,
    )


def _status(s: Section, kind: str) -> StatusSpec:
    if kind == "wheels":
        return StatusSpec(kind=kind, status_hz=0.0)
    balls = int(s.num("balls", strict=False, default=24.0)) if kind == "feed" else 0
    return StatusSpec(kind=kind, status_hz=s.num("status_hz"), balls=balls)


def _switch(s: Section, kind: str) -> SwitchSpec:
    start = math.radians(s.num("start_deg", minimum=None))
    end = math.radians(s.num("end_deg", minimum=None))
    if end <= start:
        raise ModelError(f"{s.file} [{s.table}]: end_deg must be greater than start_deg")
    return SwitchSpec(
        kind=kind,
        channel=s.text("channel", choices=SWITCH_CHANNELS),
        start_rad=start,
        end_rad=end,
        hysteresis_rad=math.radians(s.num("hysteresis_deg", strict=False)),
        delay_s=s.num("delay_ms", strict=False) * 1e-3,
        jitter_s=s.num("jitter_ms", strict=False) * 1e-3,
    )


def _gate(s: Section, kind: str) -> GateSpec:
    return GateSpec(
        kind=kind,
        channel=s.text("channel", choices=GATE_CHANNELS),
        distance_m=s.num("distance_mm") * 1e-3,
        response_s=s.num("response_ms", strict=False) * 1e-3,
        jitter_s=s.num("jitter_ms", strict=False) * 1e-3,
    )


def _curtain(s: Section, kind: str) -> CurtainSpec:
    return CurtainSpec(
        kind=kind,
        distance_m=s.num("distance_mm") * 1e-3,
        beam_pitch_m=s.num("beam_pitch_mm") * 1e-3,
        latency_s=s.num("latency_ms", strict=False) * 1e-3,
    )


PARSERS: dict[str, Callable[[Section, str], Any]] = {
    **{k: _analog for k in ANALOG_KINDS},
    **{k: _sampled for k in ("regulator", "positioner")},
    **{k: _status for k in ("valve", "feed", "safety", "wheels")},
    "proximity_switch": _switch,
    "light_gate": _gate,
    "light_curtain": _curtain,
}


def devices_from_list(raw: Any, file: str) -> tuple[DeviceSpec, ...]:
    """Parse the `[[device]]` array: known kinds only, each channel at most once."""
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise ModelError(f"{file}: 'device' must be an array of tables ([[device]])")
    out: list[DeviceSpec] = []
    seen: set[str] = set()
    for i, item in enumerate(raw):
        s = Section(item, file, f"[device] #{i + 1}")
        kind = s.text("kind")
        if kind not in PARSERS:
            raise ModelError(
                f"{file} [[device]] #{i + 1}: unknown device kind '{kind}'; "
                f"use one of {', '.join(sorted(PARSERS))}"
            )
        spec = PARSERS[kind](s, kind)
        s.done()
        key = f"{kind}:{getattr(spec, 'channel', '')}"
        if key in seen:
            what = f"channel '{spec.channel}'" if hasattr(spec, "channel") else "device"
            raise ModelError(f"{file} [[device]] #{i + 1}: a second {kind} {what}")
        seen.add(key)
        out.append(spec)
    return tuple(out)
